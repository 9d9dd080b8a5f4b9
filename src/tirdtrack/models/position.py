"""DETR sine positional encoding, exactly as STARK-S/ST use it (stark.md §1.2).

Per image, from its own padding mask: 1-based cumulative counts of un-padded cells down the rows and
along the columns, normalised by the last row / column (+ 1e-6) and scaled to 2π, divided by
``temperature ** (2 * floor(i / 2) / num_pos_feats)``; sin of even and cos of odd channel indices
are interleaved; output channels are ``[pos_y (num_pos_feats), pos_x (num_pos_feats)]``.
"""

from __future__ import annotations

import math

import torch

__all__ = ["sine_position_encoding"]


def sine_position_encoding(
    mask: torch.Tensor | None,
    height: int,
    width: int,
    num_pos_feats: int = 128,
    temperature: float = 10000.0,
    scale: float = 2 * math.pi,
    device: torch.device | None = None,
) -> torch.Tensor:
    """Positional encoding ``(B, 2 * num_pos_feats, H, W)`` float32.

    Args:
        mask: ``(B, H, W)`` bool, True = padded cell; ``None`` = no padding (returns B = 1, which
            broadcasts; this path has no boolean ops, for ONNX / TensorRT export).
        height, width: feature-map size (used when ``mask`` is None).
    """
    if mask is None:
        not_mask = torch.ones(1, height, width, dtype=torch.float32, device=device)
    else:
        not_mask = (~mask).to(torch.float32)
    y_embed = not_mask.cumsum(1)
    x_embed = not_mask.cumsum(2)
    eps = 1e-6
    y_embed = y_embed / (y_embed[:, -1:, :] + eps) * scale
    x_embed = x_embed / (x_embed[:, :, -1:] + eps) * scale
    dim_t = torch.arange(num_pos_feats, dtype=torch.float32, device=not_mask.device)
    dim_t = temperature ** (2 * torch.div(dim_t, 2, rounding_mode="floor") / num_pos_feats)
    pos_x = x_embed[..., None] / dim_t
    pos_y = y_embed[..., None] / dim_t
    # Interleave: channel 2k = sin(pos[2k]), channel 2k+1 = cos(pos[2k+1]).
    pos_x = torch.stack((pos_x[..., 0::2].sin(), pos_x[..., 1::2].cos()), dim=4).flatten(3)
    pos_y = torch.stack((pos_y[..., 0::2].sin(), pos_y[..., 1::2].cos()), dim=4).flatten(3)
    return torch.cat((pos_y, pos_x), dim=3).permute(0, 3, 1, 2)

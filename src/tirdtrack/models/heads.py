"""Prediction heads: STARK corner head, STARK-ST score head, and the multi-modality merge.

Corner head (stark.md §1.6): two independent branches (top-left, bottom-right) of four
Conv3×3 + BatchNorm2d + ReLU blocks (channels c, c/2, c/4, c/8) and a 1×1 conv to one score map,
then soft-argmax. STARK-S/ST put corners at ``cell index × stride`` (no half-cell offset, range
0…0.95 of the crop); ``offset=0.5`` gives cell centres instead.
"""

from __future__ import annotations

import itertools

import torch
from torch import nn

__all__ = ["CornerHead", "ScoreHead", "SearchMerge"]


def _conv_bn_relu(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1), nn.BatchNorm2d(cout), nn.ReLU(True))


class CornerHead(nn.Module):
    """``(B, D, H, W)`` search features → ``(B, 4)`` corners ``(x1, y1, x2, y2)`` in [0, 1]."""

    def __init__(self, in_channels: int = 256, channels: int = 256, offset: float = 0.0) -> None:
        super().__init__()
        self.offset = offset
        widths = [in_channels, channels, channels // 2, channels // 4, channels // 8]
        for corner in ("tl", "br"):
            for i in range(4):
                setattr(self, f"conv{i + 1}_{corner}", _conv_bn_relu(widths[i], widths[i + 1]))
            setattr(self, f"conv5_{corner}", nn.Conv2d(widths[4], 1, 1))

    def _branch(self, x: torch.Tensor, corner: str) -> torch.Tensor:
        for i in range(1, 6):
            x = getattr(self, f"conv{i}_{corner}")(x)
        return x

    def _soft_argmax(self, score: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Expected corner in crop pixels ``(x, y)`` over the softmax of the score map."""
        batch, _, height, width = score.shape
        prob = score.reshape(batch, height * width).softmax(dim=1)
        # Flattened coordinate vectors in pixels (cell index × stride), summed in the official
        # order so an official checkpoint reproduces the official corners to the last bit.
        cols = (torch.arange(width, dtype=prob.dtype, device=prob.device) + self.offset) * 16
        rows = (torch.arange(height, dtype=prob.dtype, device=prob.device) + self.offset) * 16
        coord_x = cols.repeat(height)
        coord_y = rows.repeat_interleave(width)
        return (coord_x * prob).sum(dim=1), (coord_y * prob).sum(dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        height, width = x.shape[-2:]
        x1, y1 = self._soft_argmax(self._branch(x, "tl"))
        x2, y2 = self._soft_argmax(self._branch(x, "br"))
        corners = torch.stack((x1, y1, x2, y2), dim=1)
        # Normalise by the crop size (feature size × stride 16), as STARK divides by img_sz.
        scale = (
            torch.tensor([width, height, width, height], dtype=corners.dtype, device=corners.device)
            * 16
        )
        return corners / scale


class ScoreHead(nn.Module):
    """STARK-ST ``cls_head``: 3-layer MLP (ReLU between) from the decoder output to one logit."""

    def __init__(self, d_model: int = 256, num_layers: int = 3) -> None:
        super().__init__()
        dims = [d_model] * num_layers + [1]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(dims))

    def forward(self, hs: torch.Tensor) -> torch.Tensor:
        """``(B, D)`` → ``(B,)`` presence logits."""
        for i, layer in enumerate(self.layers):
            hs = layer(hs)
            if i < len(self.layers) - 1:
                hs = torch.relu(hs)
        return hs.squeeze(-1)


class SearchMerge(nn.Module):
    """Merge M query-weighted search maps ``(B, D, H, W)`` into one for the corner head.

    ``sum``: plain sum (no parameters; identity for M = 1). ``concat``: 1×1 conv over the
    channel-concatenation. ``gate``: 1×1 conv → M per-pixel logits → softmax over modalities →
    weighted sum, so the head can lean on depth where thermal contrast is low and vice versa.
    """

    def __init__(self, mode: str, d_model: int, num_modalities: int) -> None:
        super().__init__()
        self.mode = mode
        self.proj: nn.Module | None = None
        if num_modalities > 1 and mode == "concat":
            self.proj = nn.Conv2d(d_model * num_modalities, d_model, 1)
        elif num_modalities > 1 and mode == "gate":
            self.proj = nn.Conv2d(d_model * num_modalities, num_modalities, 1)
        elif mode not in ("sum", "concat", "gate"):
            raise ValueError(f"unknown merge {mode!r}; expected sum, concat or gate")

    def forward(self, maps: list[torch.Tensor]) -> torch.Tensor:
        if len(maps) == 1:
            return maps[0]
        if self.proj is None:
            return torch.stack(maps, dim=0).sum(0)
        cat = torch.cat(maps, dim=1)
        if self.mode == "concat":
            return self.proj(cat)
        # Softmax over modalities: per-pixel convex weights, so the scale of the map is kept.
        weights = self.proj(cat).softmax(dim=1)
        return (torch.stack(maps, dim=1) * weights.unsqueeze(2)).sum(1)

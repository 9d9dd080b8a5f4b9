"""Prediction heads: STARK corner head, STARK-ST score head, and the multi-modality merge.

Corner head (stark.md §1.6): two independent branches (top-left, bottom-right) of four
Conv3×3 + BatchNorm2d + ReLU blocks (channels c, c/2, c/4, c/8) and a 1×1 conv to one score map,
then soft-argmax. STARK-S/ST put corners at ``cell index × stride`` (no half-cell offset, range
0…0.95 of the crop); ``offset=0.5`` gives cell centres instead.

Centre head (the fast family's default, docs/models.md): three branches of the same conv stack
give a target-centre heat map (1 channel, logits), the box size (2, sigmoid, crop-normalised) and
the sub-cell centre offset (2, sigmoid) on the search grid, as CenterNet / OSTrack do. Every cell is
supervised (focal loss on a Gaussian around the true centre), which is why it learns from far fewer
samples than the corner head's two soft-argmax points; its peak is also a presence confidence.

Each head owns its loss: ``head.loss(outputs, targets, weights)`` reads the keys that head put
into the network's output dict (``SearchOutput.as_dict()``) and returns the weighted total with
its named parts, so the trainer asks the head it trains instead of guessing from the keys.
Corner head: 5·L1 + 2·(1 − GIoU) on positives. Centre head: CenterNet's focal loss on the heat
map (Gaussian target around the true centre cell, every cell of a negative a background cell)
plus the same L1/GIoU on the box read at the true centre cell, as CenterNet trains its size and
offset maps. Score head: BCE on every sample.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import nn

from tirdtrack.core.boxes import torch_box_giou, torch_box_iou

from .losses import LossTargets, LossWeights, center_targets, focal_loss

__all__ = ["CenterHead", "CornerHead", "ScoreHead", "SearchMerge", "box_at_cells", "decode_center"]


#: a head's loss: the weighted total and its named parts (not yet detached)
LossParts = tuple[torch.Tensor, dict[str, torch.Tensor]]


def _conv_bn_relu(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1), nn.BatchNorm2d(cout), nn.ReLU(True))


class CornerHead(nn.Module):
    """``(B, D, H, W)`` search features → ``(B, 4)`` corners ``(x1, y1, x2, y2)`` in [0, 1].

    ``stride``: input pixels per feature cell (the backbone's ``stride``). The normalised corners
    do not depend on it (for a power of two not even in the last bit); it only gives the
    intermediate coordinates STARK's pixel units.
    """

    def __init__(
        self, in_channels: int = 256, channels: int = 256, offset: float = 0.0, stride: int = 1
    ) -> None:
        super().__init__()
        self.offset = offset
        self.stride = stride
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
        cols = (
            torch.arange(width, dtype=prob.dtype, device=prob.device) + self.offset
        ) * self.stride
        rows = (
            torch.arange(height, dtype=prob.dtype, device=prob.device) + self.offset
        ) * self.stride
        coord_x = cols.repeat(height)
        coord_y = rows.repeat_interleave(width)
        return (coord_x * prob).sum(dim=1), (coord_y * prob).sum(dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        height, width = x.shape[-2:]
        x1, y1 = self._soft_argmax(self._branch(x, "tl"))
        x2, y2 = self._soft_argmax(self._branch(x, "br"))
        corners = torch.stack((x1, y1, x2, y2), dim=1)
        # Normalise by the crop size (feature size × stride), as STARK divides by img_sz.
        scale = (
            torch.tensor([width, height, width, height], dtype=corners.dtype, device=corners.device)
            * self.stride
        )
        return corners / scale

    def loss(
        self, outputs: Mapping[str, torch.Tensor], targets: LossTargets, weights: LossWeights
    ) -> LossParts:
        """``l1·L1 + giou·(1 − GIoU)`` of ``outputs["boxes_xyxy"]`` ``(B, 4)`` on the positives.

        Parts ``l1``, ``giou`` and (with positives) ``iou``, the mean IoU of those boxes.
        """
        pred = outputs["boxes_xyxy"].float()
        pos = targets.positive
        parts: dict[str, torch.Tensor] = {}
        if not bool(pos.any()):
            # keep the graph connected (DDP expects every rank to produce gradients)
            total = pred.sum() * 0.0
            parts["l1"] = total.detach()
            parts["giou"] = total.detach()
            return total, parts
        pred, gt = pred[pos], targets.gt_xyxy[pos]
        l1 = F.l1_loss(pred, gt)
        giou = (1.0 - torch_box_giou(pred, gt)).mean()
        parts["l1"] = l1
        parts["giou"] = giou
        total = weights.l1 * l1 + weights.giou * giou
        with torch.no_grad():
            parts["iou"] = torch_box_iou(pred, gt).mean()
        return total, parts


def box_at_cells(
    size: torch.Tensor, offset: torch.Tensor, row: torch.Tensor, col: torch.Tensor
) -> torch.Tensor:
    """The crop-normalised ``(N, 4)`` xyxy box each centre-head sample ``i`` puts at its cell
    ``(row[i], col[i])``: centre ``((col + offset_x) / W, (row + offset_y) / H)``, size read there.

    ``size`` and ``offset`` are ``(N, 2, H, W)``; the tracker reads at the heat map's maximum, the
    loss at the true centre cell.
    """
    height, width = size.shape[-2:]
    ar = torch.arange(size.shape[0], device=size.device)
    wh = size[ar, :, row, col]
    off = offset[ar, :, row, col]
    cx = (col.to(off.dtype) + off[:, 0]) / width
    cy = (row.to(off.dtype) + off[:, 1]) / height
    return torch.stack(
        (cx - wh[:, 0] / 2, cy - wh[:, 1] / 2, cx + wh[:, 0] / 2, cy + wh[:, 1] / 2), dim=1
    )


def decode_center(
    logits: torch.Tensor,
    size: torch.Tensor,
    offset: torch.Tensor,
    window: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Centre-head maps → ``(boxes_xyxy (B, 4), peak_logit (B,))`` at the heat map's maximum.

    Args:
        logits: ``(B, H, W)`` centre logits.
        size: ``(B, 2, H, W)`` width, height in [0, 1] of the crop.
        offset: ``(B, 2, H, W)`` sub-cell x, y offset in [0, 1] of a cell.
        window: optional ``(H, W)`` weights multiplied onto the sigmoid map before the maximum
            is taken (a tracker's Hanning-window motion prior); the returned logit is the
            unweighted one at the chosen cell.
    """
    batch, width = logits.shape[0], logits.shape[-1]
    flat = logits.reshape(batch, -1)
    pick = flat if window is None else torch.sigmoid(flat) * window.reshape(1, -1)
    idx = pick.argmax(dim=1)
    row = torch.div(idx, width, rounding_mode="floor")
    col = idx - row * width
    ar = torch.arange(batch, device=logits.device)
    return box_at_cells(size, offset, row, col), flat[ar, idx]


class CenterHead(nn.Module):
    """``(B, D, H, W)`` → centre logits ``(B, H, W)``, size and offset maps ``(B, 2, H, W)``."""

    def __init__(self, in_channels: int = 256, channels: int = 256) -> None:
        super().__init__()
        widths = [in_channels, channels, channels // 2, channels // 4, channels // 8]
        for branch, out in (("ctr", 1), ("size", 2), ("offset", 2)):
            layers: list[nn.Module] = [_conv_bn_relu(widths[i], widths[i + 1]) for i in range(4)]
            layers.append(nn.Conv2d(widths[4], out, 1))
            setattr(self, branch, nn.Sequential(*layers))
        # CenterNet's prior: start the heat map near sigmoid = 0.01 so the focal loss of the many
        # background cells does not swamp the first steps.
        final = self.ctr[-1]
        assert isinstance(final, nn.Conv2d) and final.bias is not None
        nn.init.constant_(final.bias, -4.6)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        logits = self.ctr(x)[:, 0]
        size = torch.sigmoid(self.size(x))
        offset = torch.sigmoid(self.offset(x))
        return logits, size, offset

    def loss(
        self, outputs: Mapping[str, torch.Tensor], targets: LossTargets, weights: LossWeights
    ) -> LossParts:
        """``focal·focal + l1·L1 + giou·(1 − GIoU)`` of the centre maps.

        Reads ``center_logits`` ``(B, H, W)``, ``size_map`` / ``offset_map`` ``(B, 2, H, W)``
        and ``boxes_xyxy`` (the decoded box, for the logged ``iou``). The focal loss is
        normalised by the positive count; L1/GIoU use the box at the true centre cell.
        """
        logits = outputs["center_logits"].float()
        height, width = logits.shape[-2:]
        gt = targets.gt_xyxy
        pos = targets.positive
        heat, row, col, _ = center_targets(gt, height, width)
        heat = heat * pos.reshape(-1, 1, 1).to(heat.dtype)  # negatives: no target anywhere
        focal = focal_loss(logits, heat, float(pos.sum()))
        parts: dict[str, torch.Tensor] = {"focal": focal}
        total = weights.focal * focal
        if not bool(pos.any()):
            parts["l1"] = parts["giou"] = (logits.sum() * 0.0).detach()
            # keep the size and offset maps in the graph (DDP), adding exact zeros
            total = total + outputs["size_map"].sum() * 0.0 + outputs["offset_map"].sum() * 0.0
            return total, parts
        pred = box_at_cells(
            outputs["size_map"].float()[pos],
            outputs["offset_map"].float()[pos],
            row[pos],
            col[pos],
        )
        target = gt[pos]
        l1 = F.l1_loss(pred, target)
        giou = (1.0 - torch_box_giou(pred, target)).mean()
        parts["l1"] = l1
        parts["giou"] = giou
        with torch.no_grad():
            # what tracking will see: the box at the heat map's maximum
            parts["iou"] = torch_box_iou(outputs["boxes_xyxy"].float()[pos], target).mean()
        return total + weights.l1 * l1 + weights.giou * giou, parts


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

    def loss(
        self, outputs: Mapping[str, torch.Tensor], targets: LossTargets, weights: LossWeights
    ) -> LossParts:
        """``score·BCE`` of ``outputs["score_logits"]`` ``(B,)`` against the labels (part
        ``score``)."""
        logits = outputs["score_logits"].reshape(-1).float()
        bce = F.binary_cross_entropy_with_logits(logits, targets.label)
        return weights.score * bce, {"score": bce}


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

    def forward(
        self, maps: list[torch.Tensor], keep: list[torch.Tensor] | None = None
    ) -> torch.Tensor:
        """Merge ``maps``; ``keep`` (one ``(B,)`` bool per map) leaves absent maps out.

        An absent map is zeroed before ``sum``/``concat`` and gets no gate weight.
        """
        if len(maps) == 1:
            return maps[0]
        if keep is not None:
            maps = [
                mp * k.to(mp.dtype).reshape(-1, 1, 1, 1) for mp, k in zip(maps, keep, strict=True)
            ]
        if self.proj is None:
            return torch.stack(maps, dim=0).sum(0)
        cat = torch.cat(maps, dim=1)
        if self.mode == "concat":
            return self.proj(cat)
        # Softmax over modalities: per-pixel convex weights, so the scale of the map is kept.
        logits = self.proj(cat)
        if keep is not None:
            gone = ~torch.stack(keep, dim=1).to(torch.bool)  # (B, M)
            logits = logits.masked_fill(gone[:, :, None, None], float("-inf"))
        weights = logits.softmax(dim=1)
        return (torch.stack(maps, dim=1) * weights.unsqueeze(2)).sum(1)

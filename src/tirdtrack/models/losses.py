"""The pieces the heads' losses are made of (paper §IV-F, stark.md §3.2, CenterNet).

Each head owns its loss (``CornerHead.loss``, ``CenterHead.loss``, ``ScoreHead.loss`` in
``heads.py``); this module holds what they share: the targets of a batch (:class:`LossTargets`),
the weights λ of the parts (:class:`LossWeights`), the clamped ground truth, and the centre head's
Gaussian targets and focal loss.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import torch
import torch.nn.functional as F

__all__ = [
    "LossHead",
    "LossTargets",
    "LossWeights",
    "center_targets",
    "focal_loss",
    "gaussian_radius",
    "gt_xyxy_clamped",
]


def gt_xyxy_clamped(search_box_xywh_norm: torch.Tensor) -> torch.Tensor:
    """``(B, 4)`` crop-normalised xywh ground truth → xyxy clamped to the crop, ``[0, 1]``.

    The corner head can only point inside the crop, so a target partly pushed out by jitter is
    supervised with its visible part (STARK clamps the same way).
    """
    b = search_box_xywh_norm
    xyxy = torch.cat([b[:, :2], b[:, :2] + b[:, 2:]], dim=1)
    return xyxy.clamp(0.0, 1.0)


@dataclass(frozen=True)
class LossWeights:
    """λ of each loss part: ``train.l1_weight``, ``giou_weight``, ``score_weight``; the centre
    head's focal term has weight ``focal`` (1, not configurable)."""

    l1: float = 5.0
    giou: float = 2.0
    score: float = 1.0
    focal: float = 1.0


@dataclass(frozen=True)
class LossTargets:
    """What a batch says the heads should have predicted.

    Attributes:
        gt_xyxy: ``(B, 4)`` crop-normalised xyxy boxes clamped to the crop (``gt_xyxy_clamped``);
            meaningless where ``label`` is 0.
        label: ``(B,)`` float32, 1 = the target is in the search crop, 0 = a negative pair.
    """

    gt_xyxy: torch.Tensor
    label: torch.Tensor

    @classmethod
    def from_batch(cls, batch: Mapping[str, torch.Tensor]) -> LossTargets:
        """From a pair batch: ``search_box`` ``(B, 4)`` normalised xywh, ``label`` ``(B,)``."""
        label = batch["label"].to(torch.float32)
        return cls(gt_xyxy_clamped(batch["search_box"].float()), label)

    @property
    def positive(self) -> torch.Tensor:
        """``(B,)`` bool: the samples whose box is supervised."""
        return self.label > 0.5


class LossHead(Protocol):
    """A head that owns its loss (``CornerHead``, ``CenterHead``, ``ScoreHead``)."""

    def loss(
        self, outputs: Mapping[str, torch.Tensor], targets: LossTargets, weights: LossWeights
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The weighted total and its named parts, from the network's output dict."""
        ...


def gaussian_radius(
    height: torch.Tensor, width: torch.Tensor, min_overlap: float = 0.7
) -> torch.Tensor:
    """Largest centre error (units of ``height``/``width``) that keeps IoU ≥ ``min_overlap`` in
    each of CornerNet's three cases, solved exactly: both corners shifted by r (one inside, one
    outside the true box), the box shrunk by r on every side, or grown by r on every side.

    (CornerNet's published code divides each quadratic's root by 2 instead of 2a, which gives a
    larger radius; on this family's grids, where the target spans ~2.5 cells, both floor to 0 and
    the target is the single centre cell.)
    """
    hw, s = height * width, height + width
    o = min_overlap
    # (h − r)(w − r) = 2o·hw / (1 + o)  →  r² − s·r + hw(1 − o)/(1 + o) = 0, smaller root
    r1 = (s - torch.sqrt(s**2 - 4 * hw * (1 - o) / (1 + o))) / 2
    # (h − 2r)(w − 2r) = o·hw  →  4r² − 2s·r + (1 − o)hw = 0, smaller root
    r2 = (2 * s - torch.sqrt(4 * s**2 - 16 * (1 - o) * hw)) / 8
    # hw = o(h + 2r)(w + 2r)  →  4o·r² + 2o·s·r − (1 − o)hw = 0, positive root
    r3 = (-2 * o * s + torch.sqrt(4 * o**2 * s**2 + 16 * o * (1 - o) * hw)) / (8 * o)
    return torch.minimum(torch.minimum(r1, r2), r3)


def center_targets(
    gt_xyxy: torch.Tensor, height: int, width: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Centre-head targets of crop-normalised ``(B, 4)`` boxes on an ``height × width`` grid.

    Returns ``(heatmap (B, H, W), row (B,), col (B,), offset (B, 2))``: a Gaussian equal to 1 at
    the cell holding the box centre (σ = (2r + 1) / 6 with r the floored CenterNet radius in
    cells), that cell, and the centre's position inside it in [0, 1].
    """
    cx = (gt_xyxy[:, 0] + gt_xyxy[:, 2]) / 2 * width
    cy = (gt_xyxy[:, 1] + gt_xyxy[:, 3]) / 2 * height
    col = cx.floor().clamp(0, width - 1)
    row = cy.floor().clamp(0, height - 1)
    offset = torch.stack(((cx - col).clamp(0, 1), (cy - row).clamp(0, 1)), dim=1)
    w_cells = (gt_xyxy[:, 2] - gt_xyxy[:, 0]) * width
    h_cells = (gt_xyxy[:, 3] - gt_xyxy[:, 1]) * height
    radius = gaussian_radius(h_cells, w_cells).floor().clamp(min=0)
    sigma = (2 * radius + 1) / 6
    ys = torch.arange(height, dtype=gt_xyxy.dtype, device=gt_xyxy.device).reshape(1, -1, 1)
    xs = torch.arange(width, dtype=gt_xyxy.dtype, device=gt_xyxy.device).reshape(1, 1, -1)
    d2 = (xs - col.reshape(-1, 1, 1)) ** 2 + (ys - row.reshape(-1, 1, 1)) ** 2
    heat = torch.exp(-d2 / (2 * sigma.reshape(-1, 1, 1) ** 2))
    return heat, row.long(), col.long(), offset


def focal_loss(logits: torch.Tensor, target: torch.Tensor, num_pos: float) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss (α = 2, β = 4) summed and divided by ``num_pos``.

    Cells where ``target == 1`` are positives; every other cell is a negative down-weighted by
    ``(1 − target)^4``. Computed from logits with log-sigmoid, so it stays finite for any logit.
    """
    prob = torch.sigmoid(logits)
    log_p = F.logsigmoid(logits)
    log_q = F.logsigmoid(-logits)
    pos = target >= 1.0 - 1e-6
    pos_loss = -((1 - prob) ** 2) * log_p
    neg_loss = -((1 - target) ** 4) * prob**2 * log_q
    total = torch.where(pos, pos_loss, neg_loss).sum()
    return total / max(num_pos, 1.0)

"""Training objective (paper §IV-F, stark.md §3.2): 5·L1 + 2·GIoU on corners, BCE for the score.

With the dense centre head (``model.head.type: center``) the box stage adds a CenterNet focal loss
on the centre heat map (Gaussian target around the true centre cell, penalty-reduced negatives,
α = 2, β = 4, normalised by the positive count; every cell of a negative sample is a negative) and
reads the L1/GIoU box at the true centre cell, as CenterNet trains its size and offset maps.

Kept apart from the trainer (pytracking's "actor"): it maps network outputs and a batch to one
scalar loss plus its named parts, so the trainer logs ``loss/l1``, ``loss/giou``, ``loss/score``
without knowing what they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from tirdtrack.core.boxes import torch_box_giou, torch_box_iou
from tirdtrack.models.heads import box_at_cells

__all__ = ["Objective", "center_targets", "focal_loss", "gaussian_radius", "gt_xyxy_clamped"]


def gt_xyxy_clamped(search_box_xywh_norm: torch.Tensor) -> torch.Tensor:
    """``(B, 4)`` crop-normalised xywh ground truth → xyxy clamped to the crop, ``[0, 1]``.

    The corner head can only point inside the crop, so a target partly pushed out by jitter is
    supervised with its visible part (STARK clamps the same way).
    """
    b = search_box_xywh_norm
    xyxy = torch.cat([b[:, :2], b[:, :2] + b[:, 2:]], dim=1)
    return xyxy.clamp(0.0, 1.0)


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


@dataclass(frozen=True)
class Objective:
    """Weighted loss of one stage.

    Attributes:
        stage: ``"box"`` (L1 + GIoU on positives) or ``"score"`` (BCE on all samples).
        l1_weight, giou_weight, score_weight: λ of each part.
    """

    stage: str = "box"
    l1_weight: float = 5.0
    giou_weight: float = 2.0
    score_weight: float = 1.0
    focal_weight: float = 1.0

    def __call__(
        self, outputs: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Return ``(total, parts)``; ``parts`` are detached scalars for logging.

        Args:
            outputs: the network's dict: ``boxes_xyxy`` ``(B, 4)`` crop-normalised corners and,
                for the score stage, ``score_logits`` ``(B,)``.
            batch: ``search_box`` ``(B, 4)`` normalised xywh and ``label`` ``(B,)`` 1/0.
        """
        label = batch["label"].to(torch.float32)
        parts: dict[str, torch.Tensor] = {}
        if self.stage == "score":
            if "score_logits" not in outputs:
                raise ValueError("objective: stage 'score' needs a model with a score head")
            logits = outputs["score_logits"].reshape(-1).float()
            bce = F.binary_cross_entropy_with_logits(logits, label)
            parts["score"] = bce
            total = self.score_weight * bce
        elif self.stage == "box" and "center_logits" in outputs:
            total = self._center(outputs, batch, label, parts)
        elif self.stage == "box":
            pred = outputs["boxes_xyxy"].float()
            gt = gt_xyxy_clamped(batch["search_box"].float())
            pos = label > 0.5
            if not bool(pos.any()):
                # keep the graph connected (DDP expects every rank to produce gradients)
                total = pred.sum() * 0.0
                parts["l1"] = total.detach()
                parts["giou"] = total.detach()
            else:
                pred, gt = pred[pos], gt[pos]
                l1 = F.l1_loss(pred, gt)
                giou = (1.0 - torch_box_giou(pred, gt)).mean()
                parts["l1"] = l1
                parts["giou"] = giou
                total = self.l1_weight * l1 + self.giou_weight * giou
                with torch.no_grad():
                    parts["iou"] = torch_box_iou(pred, gt).mean()
        else:
            raise ValueError(f"objective: unknown stage {self.stage!r}; expected box or score")
        parts = {k: v.detach() for k, v in parts.items()}
        parts["total"] = total.detach()
        return total, parts

    def _center(
        self,
        outputs: dict[str, torch.Tensor],
        batch: dict[str, torch.Tensor],
        label: torch.Tensor,
        parts: dict[str, torch.Tensor],
    ) -> torch.Tensor:
        logits = outputs["center_logits"].float()
        height, width = logits.shape[-2:]
        gt = gt_xyxy_clamped(batch["search_box"].float())
        pos = label > 0.5
        heat, row, col, _ = center_targets(gt, height, width)
        heat = heat * pos.reshape(-1, 1, 1).to(heat.dtype)  # negatives: no target anywhere
        focal = focal_loss(logits, heat, float(pos.sum()))
        parts["focal"] = focal
        total = self.focal_weight * focal
        if not bool(pos.any()):
            parts["l1"] = parts["giou"] = (logits.sum() * 0.0).detach()
            return total + outputs["size_map"].sum() * 0.0 + outputs["offset_map"].sum() * 0.0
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
        return total + self.l1_weight * l1 + self.giou_weight * giou

"""Training objective (paper §IV-F, stark.md §3.2): 5·L1 + 2·GIoU on corners, BCE for the score.

Kept apart from the trainer (pytracking's "actor"): it maps network outputs and a batch to one
scalar loss plus its named parts, so the trainer logs ``loss/l1``, ``loss/giou``, ``loss/score``
without knowing what they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from tirdtrack.core.boxes import torch_box_giou, torch_box_iou

__all__ = ["Objective", "gt_xyxy_clamped"]


def gt_xyxy_clamped(search_box_xywh_norm: torch.Tensor) -> torch.Tensor:
    """``(B, 4)`` crop-normalised xywh ground truth → xyxy clamped to the crop, ``[0, 1]``.

    The corner head can only point inside the crop, so a target partly pushed out by jitter is
    supervised with its visible part (STARK clamps the same way).
    """
    b = search_box_xywh_norm
    xyxy = torch.cat([b[:, :2], b[:, :2] + b[:, 2:]], dim=1)
    return xyxy.clamp(0.0, 1.0)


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

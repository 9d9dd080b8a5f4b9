"""Training objective: the loss of the head a stage trains (paper §IV-F, stark.md §3.2).

The heads own their losses (``tirdtrack.models.heads``: the corner head's 5·L1 + 2·GIoU, the
centre head's focal + L1 + GIoU, the score head's BCE); the stage decides which head is asked:
``box`` the box head, ``score`` the score head. Kept apart from the trainer (pytracking's
"actor"): it maps network outputs and a batch to one scalar loss plus its named parts, so the
trainer logs ``loss/l1``, ``loss/giou``, ``loss/score`` without knowing what they are.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from tirdtrack.models.losses import (
    LossHead,
    LossTargets,
    LossWeights,
    center_targets,
    focal_loss,
    gaussian_radius,
    gt_xyxy_clamped,
)

__all__ = [
    "Objective",
    "center_targets",
    "focal_loss",
    "gaussian_radius",
    "gt_xyxy_clamped",
    "stage_head",
]

STAGES = ("box", "score")


def stage_head(model: nn.Module, stage: str) -> LossHead:
    """The head whose loss ``stage`` trains: ``box`` → ``model.box_head``, ``score`` →
    ``model.score_head``.

    Raises:
        ValueError: an unknown stage, or the score stage on a model without a score head.
    """
    if stage == "box":
        return model.box_head  # type: ignore[no-any-return]
    if stage == "score":
        head = getattr(model, "score_head", None)
        if head is None:
            raise ValueError(
                "objective: stage 'score' needs a model with a score head (model.head.score_head)"
            )
        return head  # type: ignore[no-any-return]
    raise ValueError(f"objective: unknown stage {stage!r}; expected one of {list(STAGES)}")


@dataclass(frozen=True, eq=False)
class Objective:
    """The weighted loss of one stage: ``head.loss`` on the batch's targets.

    Attributes:
        head: the head being trained (see :func:`stage_head`).
        weights: λ of each part.
    """

    head: LossHead
    weights: LossWeights = field(default_factory=LossWeights)

    @classmethod
    def for_stage(
        cls,
        model: nn.Module,
        stage: str,
        l1_weight: float = 5.0,
        giou_weight: float = 2.0,
        score_weight: float = 1.0,
    ) -> Objective:
        """The objective of ``stage`` on ``model`` with the ``train`` section's weights."""
        return cls(stage_head(model, stage), LossWeights(l1_weight, giou_weight, score_weight))

    def __call__(
        self, outputs: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Return ``(total, parts)``; ``parts`` are detached scalars for logging, with ``total``.

        Args:
            outputs: the network's dict (``SearchOutput.as_dict()``); the head reads its keys.
            batch: ``search_box`` ``(B, 4)`` normalised xywh and ``label`` ``(B,)`` 1/0.
        """
        total, parts = self.head.loss(outputs, LossTargets.from_batch(batch), self.weights)
        parts = {k: v.detach() for k, v in parts.items()}
        parts["total"] = total.detach()
        return total, parts

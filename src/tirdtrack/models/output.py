"""The typed result of one search step, and its decoding into tracker candidates.

Every network the tracker runs (the torch ``TrackerNet``, the ONNX Runtime backend) returns a
:class:`SearchOutput` from ``search(cache, crops, mask)``. The tracker never looks inside: it asks
``decode(window)`` for :class:`Candidates` (crop-normalised boxes and presence scores) and
``has_score_map`` for whether a per-cell prior (``window``: Hanning × depth) can act at all. Which
head produced the output (STARK's corner head regresses one box; the dense centre head gives maps
that are decoded at their weighted maximum) is this module's business, not the tracker's.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .heads import decode_center

__all__ = ["Candidates", "SearchOutput"]


@dataclass(frozen=True)
class Candidates:
    """What the tracker reads: ``boxes_cxcywh_norm`` ``(B, 4)`` centre x, y, width, height as
    fractions of the search crop (map them back with ``core.crop.box_from_crop``) and
    ``scores`` ``(B,)`` presence confidences in [0, 1] (1 where the network has no score)."""

    boxes_cxcywh_norm: torch.Tensor
    scores: torch.Tensor


def _cxcywh(xyxy: torch.Tensor) -> torch.Tensor:
    return torch.stack(
        (
            (xyxy[:, 0] + xyxy[:, 2]) / 2,
            (xyxy[:, 1] + xyxy[:, 3]) / 2,
            xyxy[:, 2] - xyxy[:, 0],
            xyxy[:, 3] - xyxy[:, 1],
        ),
        dim=1,
    )


@dataclass(frozen=True)
class SearchOutput:
    """One search step's raw outputs (batch ``B``, feature map ``H × W`` cells).

    Attributes:
        boxes_xyxy: ``(B, 4)`` crop-normalised box of a box-regressing head (corner head);
            ``None`` when the box is decoded from the maps.
        score_logits: ``(B,)`` score-head presence logits, or ``None`` without a score head.
        center_logits: ``(B, H, W)`` centre-head heat-map logits, or ``None``.
        size_map, offset_map: ``(B, 2, H, W)`` centre-head size and sub-cell offset, or ``None``.
    """

    boxes_xyxy: torch.Tensor | None = None
    score_logits: torch.Tensor | None = None
    center_logits: torch.Tensor | None = None
    size_map: torch.Tensor | None = None
    offset_map: torch.Tensor | None = None

    def __post_init__(self) -> None:
        maps = (self.center_logits, self.size_map, self.offset_map)
        if any(m is None for m in maps) and any(m is not None for m in maps):
            raise ValueError("SearchOutput: centre-head maps come together (logits, size, offset)")
        if (self.boxes_xyxy is None) == (self.center_logits is None):
            raise ValueError("SearchOutput: give either boxes_xyxy or the centre-head maps")

    @property
    def has_score_map(self) -> bool:
        """Whether a per-cell prior (``decode``'s ``window``) changes the decoded box."""
        return self.center_logits is not None

    def _decode(self, window: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """``(boxes_xyxy, presence logits or None)``, the window applied where it can act."""
        if self.center_logits is None:
            assert self.boxes_xyxy is not None
            return self.boxes_xyxy, self.score_logits
        assert self.size_map is not None and self.offset_map is not None
        xyxy, peak = decode_center(self.center_logits, self.size_map, self.offset_map, window)
        # a score head, when present, is the presence confidence; else the heat map's peak
        return xyxy, self.score_logits if self.score_logits is not None else peak

    def decode(self, window: torch.Tensor | None = None) -> Candidates:
        """Boxes and presence scores.

        Args:
            window: optional ``(H, W)`` weights on the heat map before its maximum is taken (the
                tracker's motion / depth prior); ignored when ``has_score_map`` is false. The
                score stays the unweighted one at the chosen cell.
        """
        xyxy, logits = self._decode(window)
        if logits is None:
            scores = torch.ones(xyxy.shape[0], dtype=xyxy.dtype, device=xyxy.device)
        else:
            scores = torch.sigmoid(logits.reshape(-1))
        return Candidates(_cxcywh(xyxy), scores)

    def as_dict(self) -> dict[str, torch.Tensor]:
        """The training and export form (no window): ``boxes`` (cx, cy, w, h), ``boxes_xyxy``,
        ``score_logits`` (the score head's, else the centre head's peak) and the centre maps."""
        xyxy, logits = self._decode(None)
        out = {"boxes": _cxcywh(xyxy), "boxes_xyxy": xyxy}
        if self.center_logits is not None:
            out.update(
                center_logits=self.center_logits, size_map=self.size_map, offset_map=self.offset_map
            )
        if logits is not None:
            out["score_logits"] = logits
        return out

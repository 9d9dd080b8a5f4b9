"""The evaluation protocol: every convention a metric depends on, named in one frozen object.

Toolkits disagree (tracking-anchors-and-metrics.md §3): whether frame 0 counts, whether absent
frames are excluded or count as misses, whether IoUs are pooled over frames or averaged per
sequence, how boxes are clipped and whether IoU is continuous or rasterised. A :class:`Protocol`
fixes each choice; reports print :meth:`Protocol.describe` so that a number is never quoted without
the rules that produced it. The defaults follow the toolkit each metric is usually quoted from.
"Frame 0" below is the initialisation frame: the first frame with a ground-truth box.
"""

from __future__ import annotations

import math
import typing
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from tirdtrack.config.values import coerce_value

from .overlap import IOU_KINDS

__all__ = ["DEFAULT_PROTOCOL", "Protocol", "protocol_with_overrides"]


@dataclass(frozen=True)
class Protocol:
    """Rules for scoring tracking results.

    GOT-10k (AO, SR@τ):
        ``ao_iou``: IoU kind for AO/SR (default ``got10k_bounded``, got10k's ``rect_iou`` with the
        image bound). ``ao_drop_first_frame``: frame 0 (the initialisation) is not scored.
        Absent frames (NaN ground truth) are always excluded from AO/SR, as GOT-10k excludes
        ``cover == 0``. ``sr_thresholds``: strict ``iou > τ``. AO and SR are pooled over all frames
        of all sequences (frame-weighted, GOT-10k); the per-sequence-mean variant is reported
        beside it as ``ao_seq_mean`` / ``sr_seq_mean``.

    OTB / LaSOT (success AUC, precision, normalised precision):
        ``curve_iou``: IoU kind (default ``continuous``, got10k's ExperimentOTB).
        ``curve_first_frame_gt``: frame 0's prediction is replaced by the ground truth (OTB,
        pytracking, LaSOT). ``curve_absent``: ``"miss"`` — absent frames stay in the denominator
        and count as failures (official LaSOT MATLAB toolkit, pytracking default) — or
        ``"exclude"``. Curves are computed per sequence and averaged over sequences.
        ``success_thresholds``: ``iou > thr`` (21 points, AUC = their mean).
        ``precision_thresholds_px``: ``err <= thr``; the score is read at ``precision_at_px``.
        ``norm_precision_thresholds``: LaSOT, ``err/(w_gt, h_gt) <= thr``, read at
        ``norm_precision_at``.

    VOT long-term (Pr, Re, F over a confidence sweep):
        ``lt_iou``: ``vot_raster`` (vot-toolkit's bounded raster overlap). ``lt_resolution``: number
        of thresholds (98 quantiles of all confidences of a tracker plus ±inf).
        ``lt_first_frame``: ``"vot_init"`` — frame 0 is an empty region with confidence 0, as
        VOT's TraX runner records it — or ``"as_result"`` (the file's box and confidence, as in
        pytracking-style result files). A missing confidence reads as 0 (VOT). Sequences without
        any visible frame are left out of the Pr/Re average (VOT would divide by zero).

    Speed:
        ``fps_mode``: ``"total"`` — frames / total seconds (the robot's sustained rate) — or
        ``"mean_inverse"`` — mean of ``1/t`` (GOT-10k's "speed"); both over frames with ``t > 0``.
        ``fps_skip_first_frame``: leave out frame 0 (the initialisation); GOT-10k keeps it.
    """

    ao_iou: str = "got10k_bounded"
    ao_drop_first_frame: bool = True
    sr_thresholds: tuple[float, ...] = (0.5, 0.75, 0.85)
    curve_iou: str = "continuous"
    curve_first_frame_gt: bool = True
    curve_absent: str = "miss"
    success_thresholds: tuple[float, ...] = field(
        default_factory=lambda: tuple(float(t) for t in np.linspace(0.0, 1.0, 21))
    )
    precision_thresholds_px: tuple[float, ...] = tuple(float(t) for t in range(51))
    precision_at_px: float = 20.0
    norm_precision_thresholds: tuple[float, ...] = field(
        default_factory=lambda: tuple(float(t) for t in np.linspace(0.0, 0.5, 51))
    )
    norm_precision_at: float = 0.2
    lt_iou: str = "vot_raster"
    lt_resolution: int = 100
    lt_first_frame: str = "vot_init"
    fps_mode: str = "total"
    fps_skip_first_frame: bool = True

    def __post_init__(self) -> None:
        for name in ("ao_iou", "curve_iou", "lt_iou"):
            if getattr(self, name) not in IOU_KINDS:
                raise ValueError(f"protocol.{name}: expected one of {IOU_KINDS}")
        if self.curve_absent not in ("miss", "exclude"):
            raise ValueError("protocol.curve_absent: expected 'miss' or 'exclude'")
        if self.lt_first_frame not in ("vot_init", "as_result"):
            raise ValueError("protocol.lt_first_frame: expected 'vot_init' or 'as_result'")
        if self.fps_mode not in ("total", "mean_inverse"):
            raise ValueError("protocol.fps_mode: expected 'total' or 'mean_inverse'")
        if self.lt_resolution < 3:
            raise ValueError("protocol.lt_resolution must be at least 3")

    def to_dict(self) -> dict[str, object]:
        return asdict(self)

    def describe(self) -> list[str]:
        """Human-readable statement of each convention, one line each (reports print these)."""
        first = "dropped" if self.ao_drop_first_frame else "kept"
        absent = (
            "count as misses (denominator = all frames, LaSOT)"
            if self.curve_absent == "miss"
            else "are excluded"
        )
        lt0 = (
            "an empty region with confidence 0 (VOT TraX)"
            if self.lt_first_frame == "vot_init"
            else "the result file's box and confidence"
        )
        sr = ", ".join(f"{t:g}" for t in self.sr_thresholds)
        fps = (
            "frames / total seconds over frames with t > 0"
            if self.fps_mode == "total"
            else "mean of 1/t over frames with t > 0 (GOT-10k)"
        )
        fps += ", frame 0 left out" if self.fps_skip_first_frame else ", frame 0 included"
        return [
            f"AO, SR@{{{sr}}}: GOT-10k rules — IoU `{self.ao_iou}`, frame 0 {first}, absent "
            "frames excluded, IoUs pooled over all frames of all sequences (`ao_seq_mean` = mean "
            "of per-sequence AOs); SR counts IoU > τ.",
            f"Success AUC: OTB — {len(self.success_thresholds)} IoU thresholds in [0, 1] "
            f"(IoU > thr), IoU `{self.curve_iou}`, frame 0 := ground truth"
            f"{'' if self.curve_first_frame_gt else ' (off)'}, absent frames {absent}; "
            "per-sequence curves averaged over sequences.",
            f"Precision: centre error ≤ {self.precision_at_px:g} px; normalised precision: "
            f"LaSOT, centre error / GT size ≤ {self.norm_precision_at:g}; same frame rules.",
            f"Pr, Re, F: VOT long-term — IoU `{self.lt_iou}` (bounded raster), "
            f"{self.lt_resolution} confidence thresholds from all of a tracker's confidences, "
            f"frame 0 = {lt0}, missing confidence = 0, Pr/Re averaged over sequences, "
            "F = max over thresholds of 2·Pr·Re/(Pr+Re), Pr and Re read at that threshold.",
            f"fps: {fps}.",
        ]


DEFAULT_PROTOCOL = Protocol()


def protocol_with_overrides(base: Protocol, items: list[str]) -> Protocol:
    """Apply ``key=value`` overrides (``--set`` on the command line), typed by the field's
    annotation through the one settings coercion (:func:`tirdtrack.config.coerce_value`).

    Booleans accept ``true/false/1/0/yes/no``; tuple fields take comma-separated numbers.

    Raises:
        ValueError: an unknown key (the valid ones are listed) or a value of the wrong type.
    """
    hints = typing.get_type_hints(Protocol)
    by_name = {f.name for f in fields(Protocol)}
    changes: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or key not in by_name:
            raise ValueError(
                f"protocol override {item!r}: expected key=value with key one of "
                f"{', '.join(sorted(by_name))}"
            )
        value = coerce_value(raw.strip(), hints[key], f"protocol override {item!r}")
        numbers = value if isinstance(value, tuple) else (value,)
        if isinstance(value, tuple) and not value:
            raise ValueError(f"protocol override {item!r}: needs at least one value")
        if any(isinstance(v, float) and not math.isfinite(v) for v in numbers):
            raise ValueError(f"protocol override {item!r}: {raw!r} is not a finite number")
        changes[key] = value
    return replace(base, **changes)

"""Pure metric functions: GOT-10k AO/SR, OTB success/precision, LaSOT normalised precision, VOT
long-term Pr/Re/F, and speed.

Inputs are plain arrays (one :class:`SequenceRun` per sequence and tracker); every rule comes from
a :class:`~tirdtrack.eval.protocol.Protocol`. Nothing here reads files or imports a model, so the
results of any tracker can be scored. A NaN prediction on a frame where the target is visible
scores IoU 0 and an infinite centre error (a tracker that said "absent" when it was not).
"Frame 0" in the protocol means the initialisation frame, the first frame with a ground-truth box
(the runner starts trackers there when a sequence opens with the target hidden).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .overlap import center_error, frame_iou, iou_vot_raster, normalized_center_error
from .protocol import DEFAULT_PROTOCOL, Protocol

__all__ = [
    "SequenceRun",
    "SequenceScores",
    "TrackerScores",
    "ao_ious",
    "ao_sr",
    "curve_errors",
    "fps",
    "lt_f_score",
    "lt_inputs",
    "lt_pr_re_curves",
    "lt_thresholds",
    "score_sequence",
    "score_tracker",
    "threshold_curve",
]


@dataclass(frozen=True)
class SequenceRun:
    """One tracker's output on one sequence, with the ground truth it is scored against.

    Attributes:
        name: sequence name.
        gt_xywh: ``(N, 4)`` float64 ground truth, pixels, NaN rows = target absent.
        pred_xywh: ``(N, 4)`` float64 predictions, pixels; row 0 is the initialisation box.
        width, height: image size in pixels.
        confidence: ``(N,)`` float64 presence confidence, or ``None`` (reads as 0, VOT).
        time_s: ``(N,)`` float64 seconds per frame, or ``None``.
        tags: scenario tags of the sequence (``SequenceMeta.tags``), for per-attribute tables.
    """

    name: str
    gt_xywh: np.ndarray
    pred_xywh: np.ndarray
    width: int
    height: int
    confidence: np.ndarray | None = None
    time_s: np.ndarray | None = None
    tags: tuple[str, ...] = ()

    @classmethod
    def of(cls, seq: Any, res: Any) -> SequenceRun:
        """A sequence (``name``, ``gt_xywh``, ``meta``) and a tracker's result on it
        (``boxes_xywh``, ``confidence``, ``time_s``), as the report, the trainer's validation
        and the benchmarks score them."""
        return cls(
            seq.name,
            seq.gt_xywh,
            res.boxes_xywh,
            seq.meta.width,
            seq.meta.height,
            res.confidence,
            res.time_s,
            tuple(seq.meta.tags),
        )

    def __post_init__(self) -> None:
        gt = np.asarray(self.gt_xywh, dtype=np.float64)
        pred = np.asarray(self.pred_xywh, dtype=np.float64)
        if gt.ndim != 2 or gt.shape[1] != 4 or pred.shape != gt.shape:
            raise ValueError(
                f"{self.name}: prediction shape {pred.shape} does not match ground truth {gt.shape}"
            )
        for name in ("confidence", "time_s"):
            v = getattr(self, name)
            if v is not None and np.asarray(v).shape != (gt.shape[0],):
                raise ValueError(f"{self.name}: {name} must have shape ({gt.shape[0]},)")

    @property
    def n_frames(self) -> int:
        return int(np.asarray(self.gt_xywh).shape[0])

    @property
    def init_index(self) -> int:
        """The initialisation frame: the first with a ground-truth box (0 in every benchmark;
        later only when a sequence starts with the target hidden). ``N`` if none is visible."""
        vis = np.flatnonzero(self.visible)
        return int(vis[0]) if len(vis) else self.n_frames

    @property
    def visible(self) -> np.ndarray:
        """``(N,)`` bool, True where the ground truth is a finite box."""
        return np.all(np.isfinite(np.asarray(self.gt_xywh, dtype=np.float64)), axis=1)


# ---------------------------------------------------------------------------------------------
# GOT-10k: AO and SR


def ao_ious(run: SequenceRun, protocol: Protocol = DEFAULT_PROTOCOL) -> np.ndarray:
    """IoUs of the frames AO/SR score: visible frames, frame 0 dropped if the protocol says so."""
    gt = np.asarray(run.gt_xywh, dtype=np.float64)
    pred = np.asarray(run.pred_xywh, dtype=np.float64)
    keep = run.visible.copy()
    if protocol.ao_drop_first_frame:
        keep[: run.init_index + 1] = False
    iou = frame_iou(protocol.ao_iou, pred[keep], gt[keep], run.width, run.height)
    return np.nan_to_num(iou, nan=0.0)


def ao_sr(
    ious_per_sequence: Sequence[np.ndarray], thresholds: Iterable[float]
) -> tuple[float, dict[float, float], float, dict[float, float]]:
    """AO and SR@τ, pooled over frames (GOT-10k) and as a mean of per-sequence values.

    Returns ``(ao, sr, ao_seq_mean, sr_seq_mean)``; ``sr`` maps τ → ``mean(iou > τ)``. Sequences
    without a scored frame are left out of the per-sequence mean; NaN when nothing is scored.
    """
    thr = list(thresholds)
    scored = [np.asarray(s, dtype=np.float64) for s in ious_per_sequence if len(s)]
    if not scored:
        nan_sr = {t: math.nan for t in thr}
        return math.nan, nan_sr, math.nan, dict(nan_sr)
    # GOT-10k concatenates IoUs of all sequences: long sequences weigh more than short ones
    pooled = np.concatenate(scored)
    ao = float(np.mean(pooled))
    sr = {t: float(np.mean(pooled > t)) for t in thr}
    ao_seq = float(np.mean([np.mean(s) for s in scored]))
    sr_seq = {t: float(np.mean([np.mean(s > t) for s in scored])) for t in thr}
    return ao, sr, ao_seq, sr_seq


# ---------------------------------------------------------------------------------------------
# OTB / LaSOT curves


def curve_errors(
    run: SequenceRun, protocol: Protocol = DEFAULT_PROTOCOL
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame ``(iou, centre error px, normalised centre error)`` for the curve metrics.

    Frames the protocol excludes are removed; frames that count as misses get IoU ``-1`` and
    errors ``+inf`` (they fail every threshold).
    """
    gt = np.asarray(run.gt_xywh, dtype=np.float64)
    pred = np.asarray(run.pred_xywh, dtype=np.float64).copy()
    vis = run.visible
    k = run.init_index
    if protocol.curve_first_frame_gt and k < run.n_frames:
        pred[k] = gt[k]
    iou = np.nan_to_num(frame_iou(protocol.curve_iou, pred, gt, run.width, run.height), nan=0.0)
    ce = np.nan_to_num(center_error(pred, gt), nan=np.inf)
    nce = np.nan_to_num(normalized_center_error(pred, gt), nan=np.inf)
    if protocol.curve_absent == "exclude":
        return iou[vis], ce[vis], nce[vis]
    return np.where(vis, iou, -1.0), np.where(vis, ce, np.inf), np.where(vis, nce, np.inf)


def threshold_curve(values: np.ndarray, thresholds: Sequence[float], greater: bool) -> np.ndarray:
    """Fraction of ``values`` above (``greater``: ``v > t``) or within (``v <= t``) each ``t``."""
    v = np.asarray(values, dtype=np.float64)[:, None]
    t = np.asarray(thresholds, dtype=np.float64)[None, :]
    hits = v > t if greater else v <= t
    return hits.mean(axis=0) if v.shape[0] else np.full(t.shape[1], np.nan)


# ---------------------------------------------------------------------------------------------
# VOT long-term precision / recall / F


def lt_inputs(
    run: SequenceRun, protocol: Protocol = DEFAULT_PROTOCOL
) -> tuple[np.ndarray, np.ndarray, int]:
    """Per-frame overlaps, confidences and the visible-frame count for the long-term analysis.

    ``n_visible`` counts frames whose ground truth is not absent (VOT's non-``Special`` regions),
    frame 0 included; with ``lt_first_frame == "vot_init"`` frame 0's prediction is an empty region
    with confidence 0, as the TraX runner records the initialisation frame.
    """
    gt = np.asarray(run.gt_xywh, dtype=np.float64)
    pred = np.asarray(run.pred_xywh, dtype=np.float64)
    n = run.n_frames
    conf = np.zeros(n) if run.confidence is None else np.asarray(run.confidence, np.float64).copy()
    pred_empty = np.zeros(n, dtype=bool)
    k = run.init_index
    if protocol.lt_first_frame == "vot_init" and k < n:
        pred_empty[k] = True
        conf[k] = 0.0
    if protocol.lt_iou == "vot_raster":
        ov = iou_vot_raster(pred, gt, run.width, run.height, pred_empty=pred_empty)
    else:
        ov = np.nan_to_num(frame_iou(protocol.lt_iou, pred, gt, run.width, run.height), nan=0.0)
        ov = np.where(pred_empty | ~run.visible, 0.0, ov)
    return ov, conf, int(run.visible.sum())


def lt_thresholds(confidences: Iterable[float] | np.ndarray, resolution: int = 100) -> np.ndarray:
    """VOT's threshold sweep: ``resolution - 2`` quantiles of the pooled confidences plus ±inf.

    Confidences are sorted in descending order and picked at
    ``round(linspace(delta, n - delta, resolution - 2))`` with
    ``delta = floor(n / (resolution - 2))``; with fewer confidences than that, all of them are
    used. NaNs are ignored. Returned in descending order.
    """
    c = np.asarray(list(confidences) if not isinstance(confidences, np.ndarray) else confidences)
    c = np.sort(c[~np.isnan(c)].astype(np.float64))[::-1]
    k = resolution - 2
    if len(c) > k:
        delta = len(c) // k
        idx = np.round(np.linspace(delta, len(c) - delta, num=k)).astype(int)
        c = c[idx]
    return np.concatenate([[np.inf], c, [-np.inf]])


def lt_pr_re_curves(
    overlaps: np.ndarray, confidence: np.ndarray, n_visible: int, thresholds: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sequence precision and recall at each threshold (frames with ``confidence >= τ``).

    ``Pr(τ)`` = mean overlap of those frames (1 when none pass); ``Re(τ)`` = their overlap sum /
    ``n_visible`` (0 when none pass). Sort-and-cumsum instead of a mask per threshold.
    """
    ov = np.asarray(overlaps, dtype=np.float64)
    conf = np.asarray(confidence, dtype=np.float64)
    ok = ~np.isnan(conf)  # NaN never satisfies ``>=``
    ov, conf = ov[ok], conf[ok]
    order = np.argsort(-conf, kind="stable")
    csum = np.concatenate([[0.0], np.cumsum(ov[order])])
    # frames passing τ are the first k of the descending order (ties all pass: ">=")
    k = len(conf) - np.searchsorted(np.sort(conf), thresholds, side="left")
    total = csum[k]
    with np.errstate(divide="ignore", invalid="ignore"):
        pr = np.where(k > 0, total / np.maximum(k, 1), 1.0)
        re = np.where(k > 0, total / n_visible if n_visible else np.nan, 0.0)
    return pr, re


def lt_f_score(pr_curve: np.ndarray, re_curve: np.ndarray) -> tuple[float, float, float, int]:
    """``(Pr, Re, F, index)`` at the threshold that maximises ``F = 2·Pr·Re / (Pr + Re)``."""
    pr = np.asarray(pr_curve, dtype=np.float64)
    re = np.asarray(re_curve, dtype=np.float64)
    s = pr + re
    f = np.where(s > 0, 2.0 * pr * re / np.where(s > 0, s, 1.0), 0.0)
    i = int(np.argmax(f))
    return float(pr[i]), float(re[i]), float(f[i]), i


# ---------------------------------------------------------------------------------------------
# speed


def fps(time_s: Sequence[np.ndarray | None], protocol: Protocol = DEFAULT_PROTOCOL) -> float:
    """Frames per second over sequences' per-frame times (frames with ``t > 0``); NaN if none."""
    parts = []
    for t in time_s:
        if t is None:
            continue
        t = np.asarray(t, dtype=np.float64)
        if protocol.fps_skip_first_frame:
            t = t[1:]
        parts.append(t[np.isfinite(t) & (t > 0)])
    times = np.concatenate(parts) if parts else np.zeros(0)
    if not len(times):
        return math.nan
    if protocol.fps_mode == "total":
        return float(len(times) / times.sum())
    return float(np.mean(1.0 / times))


# ---------------------------------------------------------------------------------------------
# whole-tracker scoring


@dataclass(frozen=True)
class SequenceScores:
    """Per-sequence values (AO is this sequence's mean IoU; F at the dataset's best threshold)."""

    name: str
    n_frames: int
    n_visible: int
    ao: float
    sr: dict[float, float]
    auc: float
    precision: float
    norm_precision: float
    fps: float


@dataclass(frozen=True)
class TrackerScores:
    """Aggregate scores of one tracker over a set of sequences, with the curves for plots."""

    n_sequences: int
    n_frames: int
    ao: float
    sr: dict[float, float]
    ao_seq_mean: float
    sr_seq_mean: dict[float, float]
    auc: float
    success_curve: np.ndarray
    precision: float
    precision_curve: np.ndarray
    norm_precision: float
    norm_precision_curve: np.ndarray
    lt_precision: float
    lt_recall: float
    lt_f: float
    lt_threshold: float
    lt_thresholds: np.ndarray
    lt_pr_curve: np.ndarray
    lt_re_curve: np.ndarray
    fps: float
    sequences: list[SequenceScores] = field(default_factory=list)


def _at(values: np.ndarray, thr: float, greater: bool) -> float:
    if not len(values):
        return math.nan
    return float(np.mean(values > thr) if greater else np.mean(values <= thr))


def _sequence_scores(
    run: SequenceRun,
    ious: np.ndarray,
    curves: tuple[np.ndarray, np.ndarray, np.ndarray],
    protocol: Protocol,
) -> SequenceScores:
    iou_c, ce, nce = curves
    return SequenceScores(
        name=run.name,
        n_frames=run.n_frames,
        n_visible=int(run.visible.sum()),
        ao=float(np.mean(ious)) if len(ious) else math.nan,
        sr={t: _at(ious, t, True) for t in protocol.sr_thresholds},
        auc=float(np.mean(threshold_curve(iou_c, protocol.success_thresholds, True))),
        precision=_at(ce, protocol.precision_at_px, False),
        norm_precision=_at(nce, protocol.norm_precision_at, False),
        fps=fps([run.time_s], protocol),
    )


def score_sequence(run: SequenceRun, protocol: Protocol = DEFAULT_PROTOCOL) -> SequenceScores:
    """Scores of one sequence on its own (curve metrics, AO/SR, speed)."""
    return _sequence_scores(run, ao_ious(run, protocol), curve_errors(run, protocol), protocol)


def score_tracker(
    runs: Sequence[SequenceRun], protocol: Protocol = DEFAULT_PROTOCOL
) -> TrackerScores:
    """Score one tracker over ``runs`` (one per sequence) under ``protocol``."""
    if not runs:
        raise ValueError("score_tracker: no sequences to score")
    seq_ious = [ao_ious(r, protocol) for r in runs]
    seq_curves = [curve_errors(r, protocol) for r in runs]
    ao, sr, ao_seq, sr_seq = ao_sr(seq_ious, protocol.sr_thresholds)

    succ, prec, nprec, prec_at, nprec_at = [], [], [], [], []
    for iou_c, ce, nce in seq_curves:
        if not len(iou_c):  # "exclude" and nothing visible: no curve for this sequence
            continue
        succ.append(threshold_curve(iou_c, protocol.success_thresholds, True))
        prec.append(threshold_curve(ce, protocol.precision_thresholds_px, False))
        nprec.append(threshold_curve(nce, protocol.norm_precision_thresholds, False))
        prec_at.append(_at(ce, protocol.precision_at_px, False))
        nprec_at.append(_at(nce, protocol.norm_precision_at, False))
    n_thr = len(protocol.success_thresholds)
    succ_curve = np.mean(succ, axis=0) if succ else np.full(n_thr, np.nan)
    prec_curve = (
        np.mean(prec, axis=0) if prec else np.full(len(protocol.precision_thresholds_px), np.nan)
    )
    nprec_curve = (
        np.mean(nprec, axis=0)
        if nprec
        else np.full(len(protocol.norm_precision_thresholds), np.nan)
    )

    lt = [lt_inputs(r, protocol) for r in runs]
    # one threshold set per tracker, from all its confidences over the dataset (VOT _Thresholds)
    thr = lt_thresholds(np.concatenate([c for _, c, _ in lt]), protocol.lt_resolution)
    curves = [lt_pr_re_curves(o, c, nv, thr) for o, c, nv in lt if nv > 0]
    if curves:
        pr_mean = np.mean([p for p, _ in curves], axis=0)
        re_mean = np.mean([q for _, q in curves], axis=0)
        lt_pr, lt_re, lt_f, best = lt_f_score(pr_mean, re_mean)
        lt_thr = float(thr[best])
    else:
        pr_mean = re_mean = np.full(len(thr), np.nan)
        lt_pr = lt_re = lt_f = lt_thr = math.nan

    return TrackerScores(
        n_sequences=len(runs),
        n_frames=int(sum(r.n_frames for r in runs)),
        ao=ao,
        sr=sr,
        ao_seq_mean=ao_seq,
        sr_seq_mean=sr_seq,
        auc=float(np.mean(succ_curve)),
        success_curve=succ_curve,
        precision=float(np.mean(prec_at)) if prec_at else math.nan,
        precision_curve=prec_curve,
        norm_precision=float(np.mean(nprec_at)) if nprec_at else math.nan,
        norm_precision_curve=nprec_curve,
        lt_precision=lt_pr,
        lt_recall=lt_re,
        lt_f=lt_f,
        lt_threshold=lt_thr,
        lt_thresholds=thr,
        lt_pr_curve=pr_mean,
        lt_re_curve=re_mean,
        fps=fps([r.time_s for r in runs], protocol),
        sequences=[
            _sequence_scores(r, i, c, protocol)
            for r, i, c in zip(runs, seq_ious, seq_curves, strict=True)
        ],
    )

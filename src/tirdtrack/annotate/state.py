"""Keyframes → one box per frame: the annotation model (pure: no files, no threads, no tracker).

The user places **keyframes**: a box (the target is here) or *absent* (the target is not in the
image from this frame on). Between keyframes the tracker fills in the boxes:

- from every box keyframe a **forward run** goes up to the frame before the next keyframe (or the
  last frame), and a **backward run** down to the frame after the previous keyframe (or frame 0)
  unless that previous keyframe is *absent*;
- an *absent* keyframe holds until the next keyframe (CVAT's "outside" rule): the frames after it
  are absent, and no backward run enters them. Before the first keyframe the first keyframe's
  backward run (a box) or absence (absent) applies; a sequence without keyframes has no boxes.

Merging the two runs that cover a frame between two box keyframes ``L < f < R``: when the forward
box ``F`` and the backward box ``B`` overlap (``IoU(F, B) >= agree_iou``) the box is the
distance-weighted blend ``w·F + (1 − w)·B`` with ``w = (R − f) / (R − L)`` (each keyframe's track
counts most near its keyframe, and two independent estimates average out part of the tracker's
jitter); when they disagree one of them has drifted, and the track of the nearer keyframe is taken
(``f − L <= R − f`` → forward). Disagreeing frames and frames whose tracker score is below
``low_score`` are **low-confidence**: where the user should look first.

Runs are cached by ``(start frame, direction, start box)``; a run's first ``k`` frames do not
depend on where it stops (the tracker is causal and deterministic), so a longer run serves a
shorter need and a stopped run is a valid prefix. A correction at frame ``c`` between keyframes
``L`` and ``R`` therefore re-tracks only ``c → R`` and ``c → L``: the runs ``L → c`` and
``R → c`` are prefixes of the runs that covered the span before.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from tirdtrack.core.boxes import box_iou

__all__ = [
    "STATUS_CODES",
    "Keyframe",
    "MergeConfig",
    "MergedTrack",
    "Run",
    "RunKey",
    "RunNeed",
    "check_box",
    "merge",
    "needed_runs",
]

#: one character per frame in :attr:`MergedTrack.status` (and in the page's timeline)
STATUS_CODES = {
    "K": "keyframe with a box",
    "X": "keyframe: target absent from here",
    "a": "absent (after an absent keyframe)",
    "t": "tracked",
    "l": "tracked, low confidence (runs disagree or low score)",
    "p": "pending: not all of its runs are tracked yet (a box may already show)",
    "-": "no keyframe yet",
}


def check_box(box_xywh: Iterable[float], width: int, height: int, where: str) -> tuple[float, ...]:
    """A keyframe box as a tuple, or ValueError naming ``where`` and the fault.

    Boxes must be 4 finite numbers, at least 1 px wide and high, and overlap the image (a box may
    hang over the border, as the dataset format allows).
    """
    try:
        vals = tuple(float(v) for v in box_xywh)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: box_xywh must be 4 numbers, got {box_xywh!r}") from None
    if len(vals) != 4:
        raise ValueError(f"{where}: box_xywh must be 4 numbers x, y, w, h, got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{where}: box_xywh {list(vals)} has a non-finite value")
    x, y, w, h = vals
    if w < 1.0 or h < 1.0:
        raise ValueError(f"{where}: box {list(vals)} is smaller than 1 px (w and h must be >= 1)")
    if x >= width or y >= height or x + w <= 0 or y + h <= 0:
        raise ValueError(f"{where}: box {list(vals)} lies outside the {width}x{height} image")
    return vals


@dataclass(frozen=True)
class Keyframe:
    """A user decision on one frame: ``box_xywh`` (pixels) or ``None`` = target absent."""

    frame: int
    box_xywh: tuple[float, float, float, float] | None

    @property
    def absent(self) -> bool:
        return self.box_xywh is None

    def to_json(self) -> dict[str, object]:
        if self.box_xywh is None:
            return {"frame": self.frame, "absent": True}
        return {"frame": self.frame, "box_xywh": list(self.box_xywh)}


@dataclass(frozen=True)
class RunKey:
    """Identity of a tracker run: where it starts, which way (+1 forward, −1 backward), from
    which box. The tracker that runs it is fixed per sequence by the session."""

    start: int
    direction: int
    box_xywh: tuple[float, float, float, float]


@dataclass(frozen=True)
class RunNeed:
    """A run that the current keyframes need, and the last frame it must reach (inclusive)."""

    key: RunKey
    stop: int

    @property
    def length(self) -> int:
        """Frames to track beyond the start frame."""
        return abs(self.stop - self.key.start)


@dataclass
class Run:
    """A (possibly partial) tracker run: ``boxes_xywh[j]`` / ``scores[j]`` are frame
    ``start + (j + 1) · direction``, for ``j < done``. Arrays grow when a longer need arrives."""

    key: RunKey
    boxes_xywh: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    scores: np.ndarray = field(default_factory=lambda: np.zeros(0))
    done: int = 0

    def covers(self, frame: int) -> bool:
        steps = (frame - self.key.start) * self.key.direction
        return 0 < steps <= self.done

    def at(self, frame: int) -> tuple[np.ndarray, float]:
        j = (frame - self.key.start) * self.key.direction - 1
        return self.boxes_xywh[j], float(self.scores[j])

    def satisfies(self, need: RunNeed) -> bool:
        return self.done >= need.length

    def append(self, box_xywh: np.ndarray, score: float, capacity: int) -> None:
        """Store the next frame's result (``capacity``: frames the current need asks for)."""
        if self.done >= len(self.scores):
            size = max(capacity, self.done + 1)
            boxes = np.full((size, 4), np.nan)
            scores = np.zeros(size)
            boxes[: self.done] = self.boxes_xywh[: self.done]
            scores[: self.done] = self.scores[: self.done]
            self.boxes_xywh, self.scores = boxes, scores
        self.boxes_xywh[self.done] = box_xywh
        self.scores[self.done] = score
        self.done += 1


def needed_runs(keyframes: Mapping[int, Keyframe], n_frames: int) -> list[RunNeed]:
    """The runs the keyframes call for (see the module docstring), in frame order."""
    order = sorted(keyframes)
    needs: list[RunNeed] = []
    for j, k in enumerate(order):
        kf = keyframes[k]
        if kf.box_xywh is None:
            continue
        prev = order[j - 1] if j > 0 else None
        nxt = order[j + 1] if j + 1 < len(order) else None
        back_stop = 0 if prev is None else prev + 1
        if back_stop < k and (prev is None or not keyframes[prev].absent):
            needs.append(RunNeed(RunKey(k, -1, kf.box_xywh), back_stop))
        fwd_stop = n_frames - 1 if nxt is None else nxt - 1
        if fwd_stop > k:
            needs.append(RunNeed(RunKey(k, +1, kf.box_xywh), fwd_stop))
    return needs


@dataclass(frozen=True)
class MergeConfig:
    """How two runs over one span become one box per frame.

    Attributes:
        agree_iou: forward and backward boxes overlapping at least this much are blended; below it
            the nearer keyframe's track is taken and the frame is flagged low-confidence.
        low_score: tracker scores below this flag a frame low-confidence.
        smooth_frames: tracked boxes are the mean over this many frames centred on them (odd;
            1 = off), taken over tracked and keyframe neighbours only: the tracker's box jitters
            from frame to frame more than a person's extent does (on a simulated 500-frame walk a
            3-frame mean raised the frames with IoU >= 0.7 from 60 % to 66 % of those on the
            target). Low-confidence frames are neither smoothed nor used: two tracks meet there.
    """

    agree_iou: float = 0.5
    low_score: float = 0.2
    smooth_frames: int = 3

    def __post_init__(self) -> None:
        if self.smooth_frames < 1 or self.smooth_frames % 2 == 0:
            raise ValueError(f"smooth_frames must be odd and >= 1, got {self.smooth_frames}")
        if not 0.0 <= self.agree_iou <= 1.0:
            raise ValueError(f"agree_iou must be in [0, 1], got {self.agree_iou}")
        if not 0.0 <= self.low_score <= 1.0:
            raise ValueError(f"low_score must be in [0, 1], got {self.low_score}")


@dataclass(frozen=True)
class MergedTrack:
    """The annotation of every frame.

    Attributes:
        boxes_xywh: ``(N, 4)`` float64 pixels; NaN rows where absent, pending or unannotated.
        scores: ``(N,)`` the tracker score behind each box (1 on box keyframes, NaN elsewhere
            without a box).
        status: ``N`` characters of :data:`STATUS_CODES`.
    """

    boxes_xywh: np.ndarray
    scores: np.ndarray
    status: str

    def low_frames(self) -> np.ndarray:
        return np.flatnonzero(np.frombuffer(self.status.encode(), dtype=np.uint8) == ord("l"))


def _side(run: Run | None, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A run's boxes, scores and coverage over ``frames`` (NaN / False where it has none)."""
    m = len(frames)
    boxes = np.full((m, 4), np.nan)
    scores = np.full(m, np.nan)
    if run is None:
        return boxes, scores, np.zeros(m, dtype=bool)
    steps = (frames - run.key.start) * run.key.direction
    have = (steps > 0) & (steps <= run.done)
    boxes[have] = run.boxes_xywh[steps[have] - 1]
    scores[have] = run.scores[steps[have] - 1]
    return boxes, scores, have


def merge(
    keyframes: Mapping[int, Keyframe],
    runs: Mapping[RunKey, Run],
    n_frames: int,
    cfg: MergeConfig = MergeConfig(),
) -> MergedTrack:
    """Combine keyframes and the runs computed so far into one box per frame."""
    boxes = np.full((n_frames, 4), np.nan)
    scores = np.full(n_frames, np.nan)
    status = bytearray(b"-" * n_frames)
    order = sorted(keyframes)
    if not order:
        return MergedTrack(boxes, scores, status.decode())
    for k in order:
        kf = keyframes[k]
        if kf.box_xywh is None:
            status[k] = ord("X")
        else:
            boxes[k] = kf.box_xywh
            scores[k] = 1.0
            status[k] = ord("K")
    bounds: list[int | None] = [None, *order, None]
    for left, right in itertools.pairwise(bounds):
        lo = -1 if left is None else left
        hi = n_frames if right is None else right
        if hi - lo <= 1:
            continue
        left_kf = keyframes[left] if left is not None else None
        right_kf = keyframes[right] if right is not None else None
        if left_kf is not None and left_kf.absent:
            status[lo + 1 : hi] = b"a" * (hi - lo - 1)
            continue
        if left_kf is None and right_kf is not None and right_kf.absent:
            status[lo + 1 : hi] = b"a" * (hi - lo - 1)
            continue
        fwd = runs.get(RunKey(left, +1, left_kf.box_xywh)) if left_kf is not None else None
        bwd = None
        if right_kf is not None and right_kf.box_xywh is not None:
            bwd = runs.get(RunKey(right, -1, right_kf.box_xywh))
        both = left_kf is not None and right_kf is not None and not right_kf.absent
        frames = np.arange(lo + 1, hi)
        fb, fs, hf = _side(fwd, frames)
        bb, bs, hb = _side(bwd, frames)
        two = hf & hb
        with np.errstate(invalid="ignore"):
            agree = two & (box_iou(fb, bb) >= cfg.agree_iou)
        span_boxes = np.where(hf[:, None], fb, bb)
        span_scores = np.where(hf, fs, bs)
        if two.any():
            assert left is not None and right is not None
            w = (right - frames) / (right - left)
            blend_b = w[:, None] * fb + (1.0 - w[:, None]) * bb
            blend_s = w * fs + (1.0 - w) * bs
            nearer_fwd = frames - left <= right - frames
            pick_b = np.where(nearer_fwd[:, None], fb, bb)
            pick_s = np.where(nearer_fwd, fs, bs)
            span_boxes = np.where(
                two[:, None], np.where(agree[:, None], blend_b, pick_b), span_boxes
            )
            span_scores = np.where(two, np.where(agree, blend_s, pick_s), span_scores)
        have = hf | hb
        with np.errstate(invalid="ignore"):
            low = have & ((two & ~agree) | (span_scores < cfg.low_score))
        # one side still pending between two box keyframes: shown, but not yet final
        pending = ~have | (both & have & ~two & ~low)
        codes = np.where(low, ord("l"), np.where(pending, ord("p"), ord("t"))).astype(np.uint8)
        boxes[lo + 1 : hi] = np.where(have[:, None], span_boxes, np.nan)
        scores[lo + 1 : hi] = np.where(have, span_scores, np.nan)
        status[lo + 1 : hi] = codes.tobytes()
    if cfg.smooth_frames > 1:
        boxes = _smooth(boxes, status, cfg.smooth_frames // 2)
    return MergedTrack(boxes, scores, status.decode())


def _smooth(boxes: np.ndarray, status: bytearray, radius: int) -> np.ndarray:
    """Mean of each tracked box over the widest window of at most ``radius`` frames either side
    that holds only tracked or keyframe boxes. The window stays centred (it shrinks at the ends
    of a span), so a box moving at constant speed keeps its place."""
    codes = np.frombuffer(bytes(status), dtype=np.uint8)
    usable = (codes == ord("t")) | (codes == ord("K"))
    n = len(codes)
    out = boxes.copy()
    # prefix sums: a window's count of usable frames and its sum of boxes in O(1)
    count = np.concatenate([[0], np.cumsum(usable)])
    total = np.concatenate([np.zeros((1, 4)), np.cumsum(np.where(usable[:, None], boxes, 0.0), 0)])
    tracked = codes == ord("t")
    done = np.zeros(n, dtype=bool)
    f = np.arange(n)
    for r in range(radius, 0, -1):  # the widest window that fits wins
        lo, hi = f - r, f + r + 1
        fits = tracked & ~done & (lo >= 0) & (hi <= n)
        idx = np.flatnonzero(fits)
        full = count[hi[idx]] - count[lo[idx]] == 2 * r + 1
        idx = idx[full]
        out[idx] = (total[hi[idx]] - total[lo[idx]]) / (2 * r + 1)
        done[idx] = True
    return out

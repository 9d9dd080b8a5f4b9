"""Long-term tracking around ``NetTracker``: re-detection, distractor memory, calibrated presence.

``NetTracker`` searches a window around its last box. When its presence score stays below the lost
threshold for ``after`` frames, :class:`LongTerm` looks beyond that window:

1. **Proposals.** :func:`tirdtrack.track.proposals.thermal_proposals` lists the warm person-shaped
   blobs of the frame, with their LiDAR depth.
2. **Priors.** Each proposal gets a prior from depth consistency (its depth against the target's
   last known depth, tolerance ``0.3 m + 0.1 m`` per frame lost: walking speed at 25 fps), from
   motion (its distance from the last confident box, tolerance growing by 20 % of the box diagonal
   per frame lost) and from the distractor memory (below). Each factor has a floor, so a prior
   ranks candidates but never excludes one: only the network decides whether it is the target.
3. **Verification.** The ``k`` best by ``person score × prior`` that do not lie inside the local
   window already searched are verified: the network's normal search step on a crop centred on
   each (same template, same Hanning and depth windows). A frame therefore costs at most ``1 + k``
   network steps plus the proposals (default ``k = 1``; ``k = 2`` measured 3.25 × a normal frame
   on a heavily loaded CPU, over the issue's 3 × budget).
4. **Decision.** The candidate with the best ``network score × prior`` is taken when its raw
   network score reaches ``redetect_threshold`` (0.35 for the shipped TIR-D: a calibrated
   P(right) of about 0.8 on val), its depth, where known, lies within ``0.5 m + 0.05 m`` per lost
   frame (at most 2.5 m) of the target's last one, and its box is not on a remembered distractor;
   the tracker then returns to local tracking from its box.

**Challenges.** A network can follow a warm cabinet with a confident score after the person left
(the heat-map peak says "warm and template-like", not "this person"). When no person proposal has
supported the confident local box for ``after`` frames (checked every 5th frame, so that normal
frames rarely pay for the proposals), the same verification runs on the other
proposals, and one the network scores above both ``redetect_threshold`` and the local box (by
0.05) takes over; the local box is kept otherwise.

**Distractor memory.** Every ``NetTracker`` frame on which the target is confidently tracked, the
proposals that do not overlap the target box are other people (or warm objects); each is kept as a
track (centre, velocity, depth, age), associated frame to frame by nearest centre. A crossing person
is then recognised: the local search's box is *suspect* when it lies on a remembered distractor
(centre within half a box diagonal of the distractor's predicted centre, and, where depth exists,
at its depth rather than the target's); a suspect frame counts as lost (the state holds, the score
reported is low) and re-detection looks for the target among the proposals, the distractor track
down-weighted. The dynamic template is updated only on confident frames with no distractor near
the box and no strong second peak in the heat map (``ambiguous``).

**Presence calibration.** ``calibrate(score)`` maps the network's raw presence score through a
monotone piecewise-linear curve (``score_calibration`` knots, fitted on validation sequences by
``benchmarks/fit_longterm.py``) to ``P(target present and boxed)``; thresholds keep acting on the
raw score, so a calibration changes the reported number only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tirdtrack.core.boxes import box_iou
from tirdtrack.core.crop import box_from_crop, clip_box_margin, crop_params
from tirdtrack.core.sequence import Frame

from .localize import localize
from .proposals import Proposal, thermal_proposals

__all__ = ["DistractorMemory", "LongTerm", "PresenceCalibration", "secondary_peak"]

#: a prior factor never goes below this: priors rank candidates, the network decides
_PRIOR_FLOOR = 0.25
#: per-frame growth of the depth tolerance while lost (2.5 m/s at 25 fps)
_DEPTH_GROWTH_M = 0.1
_DEPTH_BASE_M = 0.3
#: the hard depth gate of a re-detected box: base, growth per lost frame, cap (m)
_GATE_BASE_M, _GATE_GROWTH_M, _GATE_MAX_M = 0.5, 0.05, 2.5
#: confident frames are checked for a supporting person proposal every this many frames
_SUPPORT_EVERY = 5
#: per-frame growth of the motion tolerance while lost, in box diagonals
_MOTION_GROWTH = 0.2


def _center(box: np.ndarray) -> np.ndarray:
    return np.array([box[0] + box[2] / 2, box[1] + box[3] / 2])


def _gauss(x: float, sigma: float) -> float:
    return math.exp(-0.5 * (x / max(sigma, 1e-9)) ** 2)


@dataclass(frozen=True)
class PresenceCalibration:
    """A monotone map raw score → probability, by linear interpolation between knots.

    ``knots`` is the flat tuple ``(x0, y0, x1, y1, ...)`` with ascending ``x`` and non-decreasing
    ``y`` in [0, 1] (TrackConfig's ``score_calibration``); empty = identity.
    """

    knots: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        k = tuple(float(v) for v in self.knots)
        if len(k) % 2 or len(k) == 2:
            raise ValueError(
                f"score_calibration: needs an even number (>= 4) of values x0, y0, x1, y1, ...; "
                f"got {len(k)}"
            )
        xs, ys = np.array(k[0::2]), np.array(k[1::2])
        if len(xs) and (np.any(np.diff(xs) <= 0) or np.any(np.diff(ys) < 0)):
            raise ValueError("score_calibration: x must increase and y must not decrease")
        if len(ys) and (ys.min() < 0 or ys.max() > 1):
            raise ValueError("score_calibration: probabilities must lie in [0, 1]")
        object.__setattr__(self, "knots", k)

    def __call__(self, score: float) -> float:
        if not self.knots:
            return float(score)
        return float(np.interp(score, self.knots[0::2], self.knots[1::2]))


def secondary_peak(logits: np.ndarray, min_cells: int = 2) -> float:
    """The ratio ``second peak / first peak`` of a ``(H, W)`` centre-logit map, as sigmoids.

    The second peak is the largest value at least ``min_cells`` cells (Chebyshev) from the first:
    close to 1 when two places look like the target (a twin, a crossing person), near 0 otherwise.
    """
    p = 1.0 / (1.0 + np.exp(-np.asarray(logits, dtype=np.float64)))
    r, c = np.unravel_index(int(np.argmax(p)), p.shape)
    first = float(p[r, c])
    masked = p.copy()
    masked[max(0, r - min_cells + 1) : r + min_cells, max(0, c - min_cells + 1) : c + min_cells] = (
        0.0
    )
    return float(masked.max()) / first if first > 0 else 0.0


@dataclass
class _Other:
    center: np.ndarray
    size: np.ndarray
    depth_m: float
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    age: int = 0

    def predicted(self) -> np.ndarray:
        return self.center + self.velocity * self.age


class DistractorMemory:
    """Other people seen beside the target, followed by nearest-centre association.

    Args:
        max_age: frames a track survives unseen.
        max_tracks: at most this many tracks (the most recently seen win).
    """

    def __init__(self, max_age: int = 50, max_tracks: int = 6) -> None:
        self.max_age = int(max_age)
        self.max_tracks = int(max_tracks)
        self.tracks: list[_Other] = []

    def reset(self) -> None:
        self.tracks = []

    def update(self, proposals: Sequence[Proposal], target_box: np.ndarray | None) -> None:
        """Age every track, then match the proposals that are not the target (IoU < 0.1 with
        ``target_box``; all of them when it is ``None``) to the tracks or start new ones."""
        for t in self.tracks:
            t.age += 1
        others = [
            p
            for p in proposals
            if target_box is None or float(box_iou(p.box_xywh[None], target_box[None])[0]) < 0.1
        ]
        used: set[int] = set()
        for p in others:
            c = p.center
            best, best_d = -1, math.inf
            for i, t in enumerate(self.tracks):
                if i in used:
                    continue
                d = float(np.hypot(*(c - t.predicted())))
                if d < best_d and d <= 0.75 * float(np.hypot(*t.size)) + 4.0 * t.age:
                    best, best_d = i, d
            if best >= 0:
                t = self.tracks[best]
                step = (c - t.center) / max(t.age, 1)
                t.velocity = 0.5 * step + 0.5 * t.velocity
                t.center, t.size, t.age = c, p.box_xywh[2:].copy(), 0
                if math.isfinite(p.depth_m):
                    t.depth_m = p.depth_m
                used.add(best)
            else:
                self.tracks.append(_Other(c, p.box_xywh[2:].copy(), p.depth_m))
                used.add(len(self.tracks) - 1)
        self.tracks = [t for t in self.tracks if t.age <= self.max_age]
        self.tracks.sort(key=lambda t: t.age)
        del self.tracks[self.max_tracks :]

    def match(self, box: np.ndarray, depth_m: float = math.nan) -> float:
        """How much ``box`` (at ``depth_m``, NaN = unknown) looks like a remembered distractor, in
        [0, 1]: position within about half a box diagonal of a track's prediction, and depth
        within 0.5 m of it where both are known."""
        if not self.tracks:
            return 0.0
        c = _center(box)
        best = 0.0
        for t in self.tracks:
            reach = 0.5 * float(np.hypot(*t.size)) + 2.0 * t.age
            m = _gauss(float(np.hypot(*(c - t.predicted()))), reach)
            if math.isfinite(depth_m) and math.isfinite(t.depth_m):
                m *= _gauss(depth_m - t.depth_m, 0.5)
            best = max(best, m)
        return best


class LongTerm:
    """Re-detection and distractor memory for a ``NetTracker`` (see the module text).

    Args:
        redetect: search the frame's proposals after ``after`` lost frames.
        after: consecutive lost frames before re-detection starts.
        k: proposals verified by the network per re-detection frame.
        every: while lost, re-detect on every ``every``-th frame (1 = each one).
        distractors: keep the distractor memory and hold the state when the local box is on one.
        calibration: raw → reported presence score.
        ambiguity: a second heat-map peak of at least this share of the first makes a frame
            ambiguous (no template update).
        accept: raw network score a re-detected candidate needs (stricter than the lost
            threshold: adopting the wrong person is worse than waiting a frame).
    """

    def __init__(
        self,
        redetect: bool = True,
        after: int = 5,
        k: int = 1,
        every: int = 1,
        distractors: bool = False,
        calibration: PresenceCalibration | None = None,
        ambiguity: float = 0.7,
        accept: float = 0.35,
    ) -> None:
        if after < 1 or k < 1 or every < 1:
            raise ValueError(
                f"long-term: after, k and every must be >= 1, got {after}, {k}, {every}"
            )
        self.redetect = bool(redetect)
        self.after = int(after)
        self.k = int(k)
        self.every = int(every)
        self.distractors = DistractorMemory() if distractors else None
        self.calibration = calibration or PresenceCalibration()
        self.ambiguity = float(ambiguity)
        self.accept = float(accept)
        #: last confident target box and depth (re-detection's priors)
        self.last_box: np.ndarray | None = None
        self.last_depth = math.nan
        #: proposals of the current frame (computed at most once a frame)
        self._proposals: tuple[int, list[Proposal]] | None = None
        #: frames re-detected on and their network steps, for the cost benchmark
        self.redetections = 0
        self.verified = 0
        self.recovered = 0
        #: consecutive confident frames whose box no person proposal supports
        self.unsupported = 0

    # -- per-frame bookkeeping ---------------------------------------------------------------
    def reset(self, box: np.ndarray, depth_m: float | None) -> None:
        self.last_box = np.asarray(box, dtype=np.float64).copy()
        self.last_depth = math.nan if depth_m is None else float(depth_m)
        self._proposals = None
        self.unsupported = 0
        if self.distractors is not None:
            self.distractors.reset()

    def proposals(self, tracker: Any, frame: Frame) -> list[Proposal]:
        cached = self._proposals
        if cached is not None and cached[0] == frame.index:
            return cached[1]
        tir = frame.tir
        if tir is None:
            props: list[Proposal] = []
        else:
            props = thermal_proposals(tir, frame.depth_m, tracker.camera)
        self._proposals = (frame.index, props)
        return props

    def confident(self, tracker: Any, frame: Frame, box: np.ndarray, depth_m: float | None) -> None:
        """The target was tracked confidently to ``box``: remember it, update the distractors."""
        self.last_box = box.copy()
        if depth_m is None and frame.depth_m is not None and tracker.camera is not None:
            # a tracker without the depth window: the priors and the gate still need a range
            prior = self.last_depth if math.isfinite(self.last_depth) else None
            loc = localize(box, frame.depth_m, tracker.camera, prior_depth_m=prior)
            depth_m = loc.depth_m if loc.valid else None
        if depth_m is not None and math.isfinite(depth_m):
            self.last_depth = float(depth_m)
        if self.distractors is not None:
            self.distractors.update(self.proposals(tracker, frame), box)

    def suspect(self, tracker: Any, frame: Frame, box: np.ndarray) -> bool:
        """True when the local box lies on a remembered distractor rather than on the target."""
        if self.distractors is None or not self.distractors.tracks or self.last_box is None:
            return False
        depth = math.nan
        if frame.depth_m is not None and tracker.camera is not None:
            loc = localize(box, frame.depth_m, tracker.camera)
            depth = loc.depth_m if loc.valid else math.nan
        on_other = self.distractors.match(box, depth)
        # the target itself stays where it was, at its depth: it explains the box as well
        d_target = 1.0
        if math.isfinite(depth) and math.isfinite(self.last_depth):
            d_target = _gauss(depth - self.last_depth, 0.5)
        return on_other > 0.5 and on_other > d_target

    def ambiguous(self, out: dict[str, Any], box: np.ndarray) -> bool:
        """A strong second heat-map peak, or a remembered distractor next to the box."""
        logits = out.get("center_logits")
        peaks = None if logits is None else logits[0].detach().float().cpu().numpy()
        if peaks is not None and secondary_peak(peaks) >= self.ambiguity:
            return True
        if self.distractors is not None:
            c = _center(box)
            diag = float(np.hypot(box[2], box[3]))
            for t in self.distractors.tracks:
                if t.age <= 2 and float(np.hypot(*(t.predicted() - c))) < 1.5 * diag:
                    return True
        return False

    # -- re-detection --------------------------------------------------------------------------
    def due(self, lost: int) -> bool:
        return self.redetect and lost >= self.after and (lost - self.after) % self.every == 0

    def _prior(self, p: Proposal, lost: int) -> float:
        prior = 1.0
        if self.last_box is not None:
            diag = float(np.hypot(self.last_box[2], self.last_box[3]))
            dist = float(np.hypot(*(p.center - _center(self.last_box))))
            g = _gauss(dist, diag * (1.0 + _MOTION_GROWTH * lost))
            prior *= _PRIOR_FLOOR + (1.0 - _PRIOR_FLOOR) * g
        if math.isfinite(self.last_depth) and math.isfinite(p.depth_m):
            g = _gauss(p.depth_m - self.last_depth, _DEPTH_BASE_M + _DEPTH_GROWTH_M * lost)
            prior *= _PRIOR_FLOOR + (1.0 - _PRIOR_FLOOR) * g
        if self.distractors is not None:
            prior *= 1.0 - (1.0 - _PRIOR_FLOOR) * self.distractors.match(p.box_xywh, p.depth_m)
        return prior

    def _depth_ok(self, tracker: Any, frame: Frame, box: np.ndarray, lost: int) -> bool:
        """Where both are known, the candidate's depth must lie within ``0.5 m + 0.05 m`` per
        lost frame (at most 2.5 m) of the target's last one: a person at another range is
        someone else, however alike they look."""
        if not math.isfinite(self.last_depth) or frame.depth_m is None or tracker.camera is None:
            return True
        loc = localize(box, frame.depth_m, tracker.camera, prior_depth_m=self.last_depth)
        if not loc.valid:
            return True
        tol = min(_GATE_BASE_M + _GATE_GROWTH_M * lost, _GATE_MAX_M)
        return abs(loc.depth_m - self.last_depth) <= tol

    def recover(
        self, tracker: Any, frame: Frame, lost: int, searched: Any
    ) -> tuple[np.ndarray, float] | None:
        """Look for the target among the frame's proposals; ``(box, raw score)`` or ``None``.

        ``searched`` is the ``CropParams`` of the local search this frame already ran: proposals
        whose centre lies well inside it are not verified again.
        """
        props = self.proposals(tracker, frame)
        if not props:
            return None
        self.redetections += 1
        found = self._verify(tracker, frame, props, lost, searched, self.accept)
        if found is not None:
            self.recovered += 1
        return found

    def challenge(
        self, tracker: Any, frame: Frame, box: np.ndarray, score: float, searched: Any
    ) -> tuple[np.ndarray, float] | None:
        """The local box is confident but may be on a warm object: when no person proposal has
        supported it for ``after`` frames, verify the other proposals, and return one the
        network scores higher than the local box (and at least ``accept``), else ``None``."""
        if frame.index % _SUPPORT_EVERY:
            return None  # normal frames should not all pay for the proposals
        props = self.proposals(tracker, frame)
        c = _center(box)
        supported = any(
            float(box_iou(p.box_xywh[None], box[None])[0]) >= 0.3
            or (
                p.box_xywh[0] <= c[0] <= p.box_xywh[0] + p.box_xywh[2]
                and p.box_xywh[1] <= c[1] <= p.box_xywh[1] + p.box_xywh[3]
            )
            for p in props
        )
        self.unsupported = 0 if supported else self.unsupported + _SUPPORT_EVERY
        if not self.redetect or self.unsupported < self.after or not props:
            return None
        self.redetections += 1
        # no depth gate here: the range followed lately is the suspect object's own
        found = self._verify(
            tracker,
            frame,
            props,
            self.unsupported,
            searched,
            max(self.accept, score + 0.05),
            gate=False,
        )
        if found is not None:
            self.recovered += 1
            self.unsupported = 0
        return found

    def _verify(
        self,
        tracker: Any,
        frame: Frame,
        props: list[Proposal],
        lost: int,
        searched: Any,
        accept: float,
        gate: bool = True,
    ) -> tuple[np.ndarray, float] | None:
        x0, y0 = searched.x1, searched.y1
        side = searched.crop_size
        ranked = sorted(props, key=lambda p: -p.score * self._prior(p, lost))
        width, height = tracker.image_size
        size = tracker._state[2:] if self.last_box is None else self.last_box[2:]
        best: tuple[float, np.ndarray, float] | None = None
        tried = 0
        for p in ranked:
            if tried >= self.k:
                break
            c = p.center
            inner = 0.25 * side
            if x0 + inner <= c[0] <= x0 + side - inner and y0 + inner <= c[1] <= y0 + side - inner:
                continue  # the local search covered it
            tried += 1
            # centre the crop on the proposal with the target's own size, so the crop's scale
            # is the one the network tracks at
            cand = np.array([c[0] - size[0] / 2, c[1] - size[1] / 2, size[0], size[1]])
            params = crop_params(cand, tracker.net.search_factor, tracker.net.search_size)
            box_norm, score, _ = tracker._search(frame, params)
            self.verified += 1
            if not np.all(np.isfinite(box_norm)) or not math.isfinite(score):
                continue
            box = box_from_crop(box_norm.astype(np.float64), params)
            box = clip_box_margin(box, width, height, tracker._margin())
            if self.suspect(tracker, frame, box):
                continue  # the network confirms someone, but it is a remembered distractor
            if gate and not self._depth_ok(tracker, frame, box, lost):
                continue
            total = score * self._prior(p, lost)
            if score >= max(accept, tracker.lost_threshold) and (best is None or total > best[0]):
                best = (total, box, score)
        return None if best is None else (best[1], best[2])

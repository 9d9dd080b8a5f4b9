"""Pair sampling: which frames of which sequence form one (template, search) training sample.

Every choice for sample ``index`` of ``epoch`` comes from one generator seeded by
``(seed, epoch, index)``, so a sample depends on nothing else: not the worker that draws it, not
the number of workers or processes, not the order of draws. That is what makes a resumed run and
a DDP run see the same data as a plain one.

Positives (label 1): template and search frames are both visible and at most ``max_gap`` frames
apart (symmetric, as pytracking's ``interval`` mode; STARK-S draws causally forward); a one-frame
sequence, an object of a still image, is its own template and search frame. Negatives
(label 0, for the score head, STARK-ST stage 2): the search frame is one where the target is
absent, cropped around a box of ``W/8 × H/8`` at the image centre; a sequence without absent frames
gives a frame of another sequence with that sequence's own target instead (stark.md §3.2).

Distractor pairs (``distractor_prob``; after DaSiamRPN's distractor-aware training): a positive
whose frame shows another person (the sequence's ``per_frame["others_xywh"]``, ``(N, K, 4)``, NaN
rows = not in view) whose centre is within ``distractor_reach`` × √(w·h) of the target's gets
its search crop centred on a point drawn uniformly on the segment from the target's centre to
that person's (at the target's size), the label still the target. Both people are then in the
crop and either may be the nearer to its centre, so the model has to tell its own person by
appearance: neither "whoever is at the centre" nor "whoever is not" is right (crops centred on
the other person alone could teach the second rule).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass

import numpy as np

from tirdtrack.core.boxes import is_valid_box_xywh
from tirdtrack.core.sequence import Sequence

__all__ = ["PairSampler", "SampleSpec", "sample_rng"]

log = logging.getLogger(__name__)


def sample_rng(seed: int, epoch: int, index: int, stream: int = 0) -> np.random.Generator:
    """The generator for one sample; ``stream`` separates independent uses (sampling, crops)."""
    return np.random.default_rng(np.random.SeedSequence([seed, epoch, index, stream]))


@dataclass(frozen=True)
class SampleSpec:
    """Frames of one training sample.

    Attributes:
        dataset, sequence: indices into the sampler's dataset list and that dataset's sequences.
        templates: template frame indices (first = initial template).
        search_dataset, search_sequence, search_frame: where the search crop comes from.
        search_box_xywh: the box the search crop is built around (before jitter).
        label: 1.0 target present in the search crop, 0.0 negative.
    """

    dataset: int
    sequence: int
    templates: tuple[int, ...]
    search_dataset: int
    search_sequence: int
    search_frame: int
    search_box_xywh: tuple[float, float, float, float]
    label: float


class PairSampler:
    """Draws :class:`SampleSpec` from weighted datasets of sequences.

    Args:
        datasets: one list of sequences per dataset.
        weights: sampling ratio per dataset (normalised here).
        max_gap: largest frame distance between a template and the search frame.
        num_templates: template frames per sample (2 for STARK-ST).
        negative_prob: probability that a sample is a negative.
        min_visible: sequences with fewer visible frames are never drawn.
        distractor_prob: probability that a positive is a distractor pair (when the search
            frame has another person within reach; drawn only when > 0).
        distractor_reach: largest distance between the target's and the other person's
            centres, in units of the target's √(w·h).

    Raises:
        ValueError: no dataset has an eligible sequence, or weights do not match datasets.
    """

    def __init__(
        self,
        datasets: SequenceABC[SequenceABC[Sequence]],
        weights: SequenceABC[float] | None = None,
        max_gap: int = 200,
        num_templates: int = 1,
        negative_prob: float = 0.0,
        min_visible: int = 2,
        distractor_prob: float = 0.0,
        distractor_reach: float = 1.5,
    ) -> None:
        self.datasets = [list(d) for d in datasets]
        w = np.ones(len(self.datasets)) if weights is None else np.asarray(weights, np.float64)
        if w.shape != (len(self.datasets),) or np.any(w <= 0):
            raise ValueError(f"pair sampler: need one positive weight per dataset, got {weights}")
        self.max_gap = int(max_gap)
        self.num_templates = int(num_templates)
        self.negative_prob = float(negative_prob)
        self.distractor_prob = float(distractor_prob)
        self.distractor_reach = float(distractor_reach)
        # the other people in view per sequence (None: the sequence does not list them)
        self._others = [[_others_of(s) for s in d] for d in self.datasets]
        if self.distractor_prob > 0:
            for d, others in zip(self.datasets, self._others, strict=True):
                if d and all(o is None for o in others):
                    where = d[0].path or d[0].name
                    log.warning(
                        "data.distractor_prob %.2f: no sequence of the dataset of %s lists other "
                        "people (per_frame others_xywh); its pairs stay ordinary (a simulator "
                        "cache written before others_xywh existed: remove it to re-simulate)",
                        self.distractor_prob,
                        where,
                    )
        # visible frame indices per sequence (boxes finite with positive size)
        self._visible = [
            [np.flatnonzero(is_valid_box_xywh(s.gt_xywh)) for s in d] for d in self.datasets
        ]
        self._absent = [[np.flatnonzero(s.absent) for s in d] for d in self.datasets]
        # a one-frame sequence (an object of a still image: COCO, HIT-UAV) gives pairs whose
        # template and search come from that frame, told apart by the crop jitter (STARK's COCO)
        self._eligible = [
            np.array(
                [
                    j
                    for j, v in enumerate(vis)
                    if len(v) >= max(min_visible, 1) or (len(d[j]) == 1 and len(v) == 1)
                ],
                np.int64,
            )
            for d, vis in zip(self.datasets, self._visible, strict=True)
        ]
        keep = np.array([len(e) > 0 for e in self._eligible])
        if not keep.any():
            raise ValueError(
                f"pair sampler: no sequence has >= {min_visible} visible frames "
                f"({sum(len(d) for d in self.datasets)} sequences in {len(self.datasets)} datasets)"
            )
        w = np.where(keep, w, 0.0)
        self._cum = np.cumsum(w / w.sum())

    def _pick_sequence(self, rng: np.random.Generator) -> tuple[int, int]:
        d = int(np.searchsorted(self._cum, rng.random(), side="right"))
        d = min(d, len(self._cum) - 1)
        eligible = self._eligible[d]
        return d, int(eligible[rng.integers(len(eligible))])

    def _near(self, vis: np.ndarray, center: int, rng: np.random.Generator, avoid: int) -> int:
        """A visible frame within ``max_gap`` of ``center``, other than ``avoid`` when possible."""
        lo, hi = np.searchsorted(vis, [center - self.max_gap, center + self.max_gap + 1])
        window = vis[lo:hi]
        others = window[window != avoid]
        pool = others if len(others) else window
        return int(pool[rng.integers(len(pool))])

    def _distractor(
        self,
        others: np.ndarray | None,
        frame: int,
        target: tuple[float, ...],
        rng: np.random.Generator,
    ) -> tuple[float, float, float, float] | None:
        """The search-crop box of a distractor pair: ``target`` moved a uniform fraction of the
        way towards another person in ``frame`` within reach; ``None`` if there is none."""
        if others is None:
            return None
        boxes = others[frame]
        ok = is_valid_box_xywh(boxes)
        if not ok.any():
            return None
        boxes = boxes[ok]
        x, y, w, h = target
        dist = np.hypot(
            boxes[:, 0] + boxes[:, 2] / 2 - (x + w / 2), boxes[:, 1] + boxes[:, 3] / 2 - (y + h / 2)
        )
        near = np.flatnonzero(dist <= self.distractor_reach * np.sqrt(w * h))
        if not len(near):
            return None
        pick = boxes[near[rng.integers(len(near))]]
        u = rng.random()
        dx = pick[0] + pick[2] / 2 - (x + w / 2)
        dy = pick[1] + pick[3] / 2 - (y + h / 2)
        return (float(x + u * dx), float(y + u * dy), float(w), float(h))

    def sample(self, rng: np.random.Generator) -> SampleSpec:
        """One sample; all randomness from ``rng`` (see :func:`sample_rng`)."""
        negative = rng.random() < self.negative_prob
        d, j = self._pick_sequence(rng)
        vis = self._visible[d][j]
        t0 = int(vis[rng.integers(len(vis))])
        search = self._near(vis, t0, rng, avoid=t0)
        # dynamic templates (STARK-ST): visible frames near the search frame, as the tracker's
        # template update keeps a recent view of the target
        n_extra = self.num_templates - 1
        extra = tuple(self._near(vis, search, rng, avoid=search) for _ in range(n_extra))
        seq = self.datasets[d][j]
        if not negative:
            box = tuple(float(v) for v in seq.gt_xywh[search])
            if self.distractor_prob > 0 and rng.random() < self.distractor_prob:
                other = self._distractor(self._others[d][j], search, box, rng)
                if other is not None:
                    box = other  # the crop between the two people; the label stays the target
            return SampleSpec(d, j, (t0, *extra), d, j, search, box, 1.0)  # type: ignore[arg-type]
        absent = self._absent[d][j]
        if len(absent):
            frame = int(absent[rng.integers(len(absent))])
            w, h = seq.meta.width, seq.meta.height
            centre = (w * 7 / 16, h * 7 / 16, w / 8, h / 8)
            return SampleSpec(d, j, (t0, *extra), d, j, frame, centre, 0.0)
        # another sequence's target: a different person (or object) is not this target
        total = sum(len(e) for e in self._eligible)
        if total < 2:
            raise ValueError("pair sampler: negatives need absent frames or a second sequence")
        while True:
            d2, j2 = self._pick_sequence(rng)
            if (d2, j2) != (d, j):
                break
        vis2 = self._visible[d2][j2]
        frame = int(vis2[rng.integers(len(vis2))])
        box = tuple(float(v) for v in self.datasets[d2][j2].gt_xywh[frame])
        return SampleSpec(d, j, (t0, *extra), d2, j2, frame, box, 0.0)  # type: ignore[arg-type]


def _others_of(seq: Sequence) -> np.ndarray | None:
    """``per_frame["others_xywh"]`` as float64 ``(N, K, 4)``, or ``None`` if absent or empty."""
    arr = seq.per_frame.get("others_xywh")
    if arr is None:
        return None
    arr = np.asarray(arr, np.float64)
    if arr.ndim != 3 or arr.shape[0] != len(seq) or arr.shape[2] != 4:
        raise ValueError(
            f"{seq.path or seq.name}: per_frame others_xywh must be (N, K, 4) with N = "
            f"{len(seq)}, got {arr.shape}"
        )
    return arr if arr.shape[1] else None

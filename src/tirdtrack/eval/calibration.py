"""Calibration of a tracker's presence confidence: isotonic fit, knots, reliability, ECE.

A tracker's score is calibrated when, of the frames it scores ``p``, a fraction ``p`` is right.
"Right" here is the long-term analysis' notion of a useful output: the target is visible and the
box overlaps it by at least ``iou_min`` (0.5 by default), so a low score means "do not trust this
box" whether the target left the view, is hidden, or the tracker sits on a distractor.

:func:`isotonic_fit` is the pool-adjacent-violators algorithm (the least-squares monotone
non-decreasing fit); :func:`calibration_knots` thins its steps to a few ``(x, y)`` knots for
``TrackConfig.score_calibration``, which the tracker interpolates linearly. Pure numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "apply_knots",
    "calibration_knots",
    "expected_calibration_error",
    "isotonic_fit",
    "reliability_bins",
]


def isotonic_fit(scores: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pool-adjacent-violators: ``(x (k,), y (k,))`` block means of a monotone step function.

    ``x`` are the mean scores of the pooled blocks (ascending), ``y`` their label means
    (non-decreasing, in [0, 1] for 0/1 labels). NaN scores are dropped.
    """
    s = np.asarray(scores, dtype=np.float64).ravel()
    lab = np.asarray(labels, dtype=np.float64).ravel()
    if s.shape != lab.shape:
        raise ValueError(f"isotonic_fit: {s.shape[0]} scores but {lab.shape[0]} labels")
    ok = np.isfinite(s)
    s, lab = s[ok], lab[ok]
    if not len(s):
        raise ValueError("isotonic_fit: no finite scores")
    order = np.argsort(s, kind="stable")
    s, lab = s[order], lab[order]
    # one block per distinct score first, then merge neighbours while they decrease
    _, start = np.unique(s, return_index=True)
    counts = np.diff(np.append(start, len(s))).astype(np.float64)
    sums_y = np.add.reduceat(lab, start)
    sums_x = np.add.reduceat(s, start)
    blocks: list[list[float]] = []  # [sum_y, sum_x, count]
    for sy, sx, c in zip(sums_y, sums_x, counts, strict=True):
        blocks.append([sy, sx, c])
        while len(blocks) > 1 and blocks[-2][0] / blocks[-2][2] > blocks[-1][0] / blocks[-1][2]:
            sy2, sx2, c2 = blocks.pop()
            blocks[-1][0] += sy2
            blocks[-1][1] += sx2
            blocks[-1][2] += c2
    b = np.array(blocks)
    return b[:, 1] / b[:, 2], b[:, 0] / b[:, 2], b[:, 2].astype(np.int64)


def calibration_knots(
    scores: np.ndarray, labels: np.ndarray, max_knots: int = 12
) -> tuple[float, ...]:
    """At most ``max_knots + 2`` ``(x, y)`` knots of the isotonic fit, flat ``(x0, y0, ...)``.

    The sorted scores are cut into ``max_knots`` groups of equal count; each knot is a group's
    mean score and the mean of the isotonic fit over it (monotone because the fit is), so the
    knots are densest where the scores are; the lowest and the highest score close the curve
    with the fit's value there. Values are rounded to 4 decimals.
    """
    s = np.asarray(scores, dtype=np.float64).ravel()
    _, y, count = isotonic_fit(scores, labels)
    s = np.sort(s[np.isfinite(s)])
    fitted = np.repeat(y, count)
    groups = [
        g for g in np.array_split(np.arange(len(s)), max(1, min(max_knots, len(s)))) if len(g)
    ]
    # the ends of the score range with the fit there, so scores beyond the outer groups' means
    # (an absent target's near-zero peak) are not clamped to a group's average
    kx = np.round([s[0], *(s[g].mean() for g in groups), s[-1]], 4)
    ky = np.round(
        np.maximum.accumulate([fitted[0], *(fitted[g].mean() for g in groups), fitted[-1]]), 4
    )
    # equal scores in two groups (or rounding) merge knots: keep strictly increasing x
    mono = np.concatenate([[True], np.diff(kx) > 0])
    kx, ky = kx[mono], ky[mono]
    if len(kx) < 2:  # a constant score: one flat segment
        kx = np.array([kx[0], kx[0] + 1e-4])
        ky = np.array([ky[0], ky[0]])
    return tuple(float(v) for pair in zip(kx, ky, strict=True) for v in pair)


def apply_knots(scores: np.ndarray, knots: tuple[float, ...]) -> np.ndarray:
    """The tracker's map: linear interpolation through the knots, clamped at both ends."""
    return np.interp(np.asarray(scores, dtype=np.float64), knots[0::2], knots[1::2])


def reliability_bins(
    probs: np.ndarray, labels: np.ndarray, n_bins: int = 10
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equal-width bins over [0, 1]: ``(mean prob, fraction right, count)`` per bin (NaN where
    empty); a probability of exactly 1 falls into the last bin."""
    p = np.asarray(probs, dtype=np.float64).ravel()
    lab = np.asarray(labels, dtype=np.float64).ravel()
    idx = np.clip((p * n_bins).astype(int), 0, n_bins - 1)
    count = np.bincount(idx, minlength=n_bins).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.bincount(idx, weights=p, minlength=n_bins) / count
        frac = np.bincount(idx, weights=lab, minlength=n_bins) / count
    return mean_p, frac, count


def expected_calibration_error(probs: np.ndarray, labels: np.ndarray, n_bins: int = 10) -> float:
    """ECE: the count-weighted mean ``|mean prob − fraction right|`` over the reliability bins."""
    mean_p, frac, count = reliability_bins(probs, labels, n_bins)
    ok = count > 0
    return float(np.sum(count[ok] * np.abs(mean_p[ok] - frac[ok])) / np.sum(count))

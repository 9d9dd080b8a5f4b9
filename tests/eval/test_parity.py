"""Peer parity: our metrics equal got10k 0.1.3 and vot-toolkit 0.9.0 on the same random inputs.

The toolkits' own functions are called directly (no workspace, no TraX): got10k's ``rect_iou`` and
``ExperimentGOT10k._evaluate`` / ``ExperimentOTB._calc_metrics`` / ``_calc_curves`` (they do not use
``self`` beyond two bin counts), and vot's ``determine_thresholds``, ``compute_tpr_curves`` and the
``PrecisionRecallCurve`` / ``FScoreCurve`` / ``PrecisionRecall`` aggregators.
"""

from __future__ import annotations

import types

import numpy as np
import pytest

from tirdtrack.eval.metrics import SequenceRun, score_tracker
from tirdtrack.eval.overlap import iou_vot_raster
from tirdtrack.eval.protocol import Protocol

got10k_metrics = pytest.importorskip("got10k.utils.metrics")
got10k_exp = pytest.importorskip("got10k.experiments.got10k")
otb_exp = pytest.importorskip("got10k.experiments.otb")
vot_lt = pytest.importorskip("vot.analysis.longterm")
vot_region = pytest.importorskip("vot.region")
vot_shapes = pytest.importorskip("vot.region.shapes")
vot_raster = pytest.importorskip("vot.region.raster")


def _random_runs(seed: int, n_seq: int = 6, absent: bool = True) -> list[SequenceRun]:
    rng = np.random.default_rng(seed)
    runs = []
    for s in range(n_seq):
        n = int(rng.integers(20, 60))
        W, H = int(rng.integers(80, 320)), int(rng.integers(60, 240))
        wh = rng.uniform(4, 60, (n, 2))
        xy = rng.uniform(-10, [W - 10, H - 10], (n, 2))
        gt = np.c_[xy, wh]
        pred = gt + rng.normal(0, 6, (n, 4))
        pred[:, 2:] = np.abs(pred[:, 2:])
        # a few wild predictions off the image and a few far misses
        wild = rng.random(n) < 0.1
        pred[wild, :2] = rng.uniform(-80, [W + 40, H + 40], (int(wild.sum()), 2))
        if absent:
            gone = rng.random(n) < 0.15
            gone[0] = False
            gt[gone] = np.nan
        conf = np.round(rng.random(n), 2)  # rounding makes ties, which the sweep must handle
        times = rng.uniform(0.005, 0.05, n)
        runs.append(SequenceRun(f"seq{s}", gt, pred, W, H, conf, times))
    return runs


# ---------------------------------------------------------------------------------------------
# got10k


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ao_sr_equal_got10k(seed: int) -> None:
    runs = _random_runs(seed)
    protocol = Protocol(sr_thresholds=(0.5,), fps_mode="mean_inverse", fps_skip_first_frame=False)
    ours = score_tracker(runs, protocol)

    pooled, times, seq_ao = [], [], []
    for r in runs:
        anno = r.gt_xywh.copy()
        cover = np.isfinite(anno).all(axis=1).astype(int)[1:]
        anno[~np.isfinite(anno).all(axis=1)] = [1.0, 1.0, 5.0, 5.0]  # got10k keeps a box; cover=0
        ious = got10k_metrics.rect_iou(
            r.pred_xywh[1:].copy(), anno[1:].copy(), bound=(r.width, r.height)
        )
        ious = ious[cover > 0]
        pooled.append(ious)
        times.append(r.time_s)
        seq_ao.append(got10k_exp.ExperimentGOT10k._evaluate(None, ious, r.time_s)[0])
    ao, sr, speed, succ = got10k_exp.ExperimentGOT10k._evaluate(
        None, np.concatenate(pooled), np.concatenate(times)
    )
    assert ours.ao == pytest.approx(ao, abs=1e-9)
    assert ours.sr[0.5] == pytest.approx(sr, abs=1e-9)
    assert ours.fps == pytest.approx(speed, abs=1e-9)
    assert ours.ao_seq_mean == pytest.approx(np.mean(seq_ao), abs=1e-9)
    # SR@0.75 is read off got10k's 101-bin success curve (strict >), as the metrics note says
    ours75 = score_tracker(runs, Protocol(sr_thresholds=(0.75,)))
    assert ours75.sr[0.75] == pytest.approx(succ[75], abs=1e-9)


@pytest.mark.parametrize("seed", [3, 4])
def test_otb_success_and_precision_equal_got10k(seed: int) -> None:
    runs = _random_runs(seed, absent=False)
    ours = score_tracker(runs, Protocol())
    shim = types.SimpleNamespace(nbins_iou=21, nbins_ce=51)
    succ, prec = [], []
    for r in runs:
        boxes = r.pred_xywh.copy()
        boxes[0] = r.gt_xywh[0]
        ious, ce = otb_exp.ExperimentOTB._calc_metrics(None, boxes, r.gt_xywh.copy())
        s, p = otb_exp.ExperimentOTB._calc_curves(shim, ious, ce)
        succ.append(s)
        prec.append(p)
    succ_curve = np.mean(succ, axis=0)
    prec_curve = np.mean(prec, axis=0)
    np.testing.assert_allclose(ours.success_curve, succ_curve, atol=1e-9)
    np.testing.assert_allclose(ours.precision_curve, prec_curve, atol=1e-9)
    assert ours.auc == pytest.approx(np.mean(succ_curve), abs=1e-9)
    assert ours.precision == pytest.approx(prec_curve[20], abs=1e-9)


# ---------------------------------------------------------------------------------------------
# vot-toolkit long-term


class _VotSequence:
    """The two things ``compute_tpr_curves`` asks of a sequence."""

    def __init__(self, gt: list, size: tuple[int, int]) -> None:
        self._gt = gt
        self.size = size

    def groundtruth(self) -> list:
        return self._gt


def _region(b: np.ndarray):
    if np.isnan(b).any():
        return vot_region.Special(0)
    return vot_shapes.Rectangle(*[float(v) for v in b])


def _vot_pr_re_f(runs: list[SequenceRun], first_frame: str) -> tuple[float, float, float]:
    trajs, confs, seqs = [], [], []
    for r in runs:
        traj = [_region(b) for b in r.pred_xywh]
        conf = [float(c) for c in r.confidence]
        if first_frame == "vot_init":
            traj[0] = vot_region.Special(1)  # the TraX runner's initialisation marker
            conf[0] = 0.0  # no confidence property → 0
        trajs.append(traj)
        confs.append(conf)
        seqs.append(_VotSequence([_region(b) for b in r.gt_xywh], (r.width, r.height)))
    thresholds = vot_lt.determine_thresholds([c for cs in confs for c in cs], 100)
    partials = []
    for traj, conf, seq in zip(trajs, confs, seqs, strict=True):
        pr, re = vot_lt.compute_tpr_curves(traj, conf, seq, thresholds)
        partials.append(([(p, q) for p, q in zip(pr, re, strict=True)], thresholds))
    curve = vot_lt.PrecisionRecallCurve().aggregate(None, seqs, partials)
    fgrid = vot_lt.FScoreCurve().compute(None, [None], seqs, [[curve]])
    joined = vot_lt.PrecisionRecall().compute(None, [None], seqs, [[curve], fgrid])
    return joined[0, 0]


@pytest.mark.parametrize("first_frame", ["vot_init", "as_result"])
@pytest.mark.parametrize("seed", [5, 6])
def test_pr_re_f_equal_vot_toolkit(seed: int, first_frame: str) -> None:
    runs = _random_runs(seed, n_seq=5)
    ours = score_tracker(runs, Protocol(lt_first_frame=first_frame))
    pr, re, f = _vot_pr_re_f(runs, first_frame)
    assert ours.lt_precision == pytest.approx(pr, abs=1e-9)
    assert ours.lt_recall == pytest.approx(re, abs=1e-9)
    assert ours.lt_f == pytest.approx(f, abs=1e-9)


def test_pr_re_f_equal_vot_with_few_confidences() -> None:
    # fewer confidences than 98: VOT then uses every confidence as a threshold
    runs = [
        SequenceRun(r.name, r.gt_xywh[:12], r.pred_xywh[:12], r.width, r.height, r.confidence[:12])
        for r in _random_runs(7, n_seq=3)
    ]
    ours = score_tracker(runs, Protocol())
    assert (ours.lt_precision, ours.lt_recall, ours.lt_f) == pytest.approx(
        _vot_pr_re_f(runs, "vot_init"), abs=1e-9
    )


def test_raster_overlap_equals_vot_on_edge_cases() -> None:
    rng = np.random.default_rng(8)
    n, W, H = 1500, 64, 48
    p = np.c_[rng.uniform(-20, 70, (n, 2)), rng.uniform(0, 30, (n, 2))]
    g = np.c_[rng.uniform(-5, 60, (n, 2)), rng.uniform(0, 25, (n, 2))]
    p[:300] = np.round(p[:300] * 2) / 2  # exact halves: banker's rounding in both
    g[:300] = np.round(g[:300] * 2) / 2
    p[300:450, 2:] = rng.integers(0, 3, (150, 2))  # zero and one-pixel sizes
    g[450:550] = np.nan
    p[500:600] = np.nan
    ref = vot_raster.calculate_overlaps([_region(b) for b in p], [_region(b) for b in g], (W, H))
    np.testing.assert_allclose(iou_vot_raster(p, g, W, H), ref, atol=1e-12)

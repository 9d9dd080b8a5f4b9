"""Hand-computed metric values on tiny sequences (absent frames, frame 0, constant confidence)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tirdtrack.eval.metrics import (
    SequenceRun,
    ao_sr,
    lt_inputs,
    lt_thresholds,
    score_sequence,
    score_tracker,
)
from tirdtrack.eval.overlap import iou_got10k_bounded, iou_vot_raster
from tirdtrack.eval.protocol import Protocol

NAN4 = [np.nan] * 4


def _four_frames(conf=(1.0, 0.7, 0.7, 0.7), times=None) -> SequenceRun:
    """Frame 0 init; frame 1 exact (IoU 1); frame 2 shifted 5 px (IoU 1/3); frame 3 absent."""
    gt = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10], NAN4], dtype=float)
    pred = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [5, 0, 10, 10], [20, 20, 10, 10]], float)
    return SequenceRun("four", gt, pred, 100, 100, np.array(conf, float), times)


def test_ao_drops_frame_zero_and_absent_frames() -> None:
    s = score_tracker([_four_frames()])
    assert s.ao == pytest.approx(2 / 3)  # (1 + 1/3) / 2
    assert s.sr[0.5] == pytest.approx(0.5)
    assert s.sr[0.85] == pytest.approx(0.5)
    kept = score_tracker([_four_frames()], Protocol(ao_drop_first_frame=False))
    assert kept.ao == pytest.approx(7 / 9)  # (1 + 1 + 1/3) / 3


def test_ao_pooled_over_frames_versus_sequence_mean() -> None:
    ao, sr, ao_seq, sr_seq = ao_sr([np.array([1.0]), np.zeros(3)], (0.5,))
    assert ao == pytest.approx(0.25)
    assert ao_seq == pytest.approx(0.5)
    assert sr[0.5] == pytest.approx(0.25) and sr_seq[0.5] == pytest.approx(0.5)


def test_sr_is_strictly_greater() -> None:
    _, sr, _, _ = ao_sr([np.array([0.5, 0.75, 0.85, 0.9])], (0.5, 0.75, 0.85))
    assert sr == {0.5: 0.75, 0.75: 0.5, 0.85: 0.25}


def test_success_auc_precision_with_absent_as_miss_or_excluded() -> None:
    run = _four_frames()
    s = score_tracker([run])
    # IoUs (frame 0 := GT) 1, 1, 1/3, miss; IoU 1 passes 20 of 21 thresholds, 1/3 passes 7
    assert s.auc == pytest.approx(47 / 84)
    assert s.success_curve[0] == pytest.approx(0.75)
    assert s.success_curve[10] == pytest.approx(0.5)
    assert s.success_curve[20] == 0.0
    # centre errors 0, 0, 5 px, miss
    assert s.precision == pytest.approx(0.75)
    assert s.precision_curve[4] == pytest.approx(0.5)
    assert s.norm_precision == pytest.approx(0.5)  # 5 px / 10 px = 0.5 > 0.2
    ex = score_tracker([run], Protocol(curve_absent="exclude"))
    assert ex.auc == pytest.approx(47 / 63)
    assert ex.precision == pytest.approx(1.0)


def test_first_frame_replaced_by_gt_for_curves() -> None:
    run = _four_frames()
    bad0 = SequenceRun(
        run.name, run.gt_xywh, np.vstack([[50, 50, 5, 5], run.pred_xywh[1:]]), 100, 100
    )
    assert score_tracker([bad0]).auc == pytest.approx(47 / 84)
    off = score_tracker([bad0], Protocol(curve_first_frame_gt=False))
    assert off.auc == pytest.approx(27 / 84)


def test_constant_confidence_gives_single_operating_point() -> None:
    s = score_tracker([_four_frames()])
    # overlaps (VOT init frame = empty region, conf 0): 0, 1, 1/3, 0; visible frames: 3.
    # τ = 0.7 → frames 1..3: Pr = (4/3)/3, Re = (4/3)/3 → F = 4/9 (τ ≤ 0 gives F = 8/21).
    assert s.lt_precision == pytest.approx(4 / 9)
    assert s.lt_recall == pytest.approx(4 / 9)
    assert s.lt_f == pytest.approx(4 / 9)
    assert s.lt_threshold == pytest.approx(0.7)


def test_low_confidence_on_absent_frame_raises_f() -> None:
    s = score_tracker([_four_frames(conf=(1.0, 0.7, 0.7, 0.1))])
    assert s.lt_precision == pytest.approx(2 / 3)
    assert s.lt_recall == pytest.approx(4 / 9)
    assert s.lt_f == pytest.approx(8 / 15)


def test_no_confidence_reads_as_zero() -> None:
    run = _four_frames()
    none = SequenceRun(run.name, run.gt_xywh, run.pred_xywh, 100, 100)
    s = score_tracker([none])
    # only τ ≤ 0 admits frames: all 4 → Pr = (4/3)/4, Re = 4/9
    assert s.lt_precision == pytest.approx(1 / 3)
    assert s.lt_recall == pytest.approx(4 / 9)
    assert s.lt_f == pytest.approx(8 / 21)


def test_first_frame_as_result_counts_init_box() -> None:
    ov, conf, nv = lt_inputs(_four_frames(), Protocol(lt_first_frame="as_result"))
    np.testing.assert_allclose(ov, [1, 1, 1 / 3, 0])
    np.testing.assert_allclose(conf, [1.0, 0.7, 0.7, 0.7])
    assert nv == 3


def test_vot_empty_prediction_on_absent_frame_overlaps_one() -> None:
    # VOT pitfall §3.4.2: two empty regions overlap 1 by definition
    assert iou_vot_raster(np.array([NAN4]), np.array([NAN4]), 50, 50)[0] == 1.0


def test_lt_thresholds_quantiles() -> None:
    thr = lt_thresholds(np.arange(200.0), 100)
    assert len(thr) == 100 and thr[0] == math.inf and thr[-1] == -math.inf
    # descending 199..0, delta = 2, indices round(linspace(2, 198, 98)) → values 197 … 1
    assert thr[1] == 197.0 and thr[-2] == 1.0
    assert list(lt_thresholds(np.array([0.2, np.nan, 0.9]), 100)) == [math.inf, 0.9, 0.2, -math.inf]


def test_got10k_bounding_keeps_width_of_box_off_left_edge() -> None:
    # x = -10 clamps to 0 and w = 30 stays 30 (got10k's rect_iou), so this is a perfect match
    iou = iou_got10k_bounded(np.array([[-10, 0, 30, 10.0]]), np.array([[0, 0, 30, 10.0]]), 100, 50)
    assert iou[0] == pytest.approx(1.0)


def test_nan_prediction_on_visible_frame_scores_zero() -> None:
    run = _four_frames()
    pred = run.pred_xywh.copy()
    pred[1] = np.nan
    s = score_tracker([SequenceRun("n", run.gt_xywh, pred, 100, 100)])
    assert s.ao == pytest.approx(1 / 6)  # (0 + 1/3) / 2
    assert np.isfinite(s.auc) and np.isfinite(s.lt_f)


def test_fps_modes() -> None:
    run = _four_frames(times=np.array([0.5, 0.1, 0.1, 0.2]))
    assert score_sequence(run).fps == pytest.approx(7.5)  # 3 frames / 0.4 s
    mi = Protocol(fps_mode="mean_inverse")
    assert score_sequence(run, mi).fps == pytest.approx(25 / 3)
    assert math.isnan(score_sequence(_four_frames()).fps)


def test_shape_mismatch_is_rejected() -> None:
    with pytest.raises(ValueError, match="does not match"):
        SequenceRun("x", np.zeros((3, 4)), np.zeros((2, 4)), 10, 10)
    with pytest.raises(ValueError, match="curve_absent"):
        Protocol(curve_absent="ignore")


def test_init_frame_is_the_first_visible_frame() -> None:
    run = _four_frames()
    gt = np.vstack([[NAN4], run.gt_xywh])
    pred = np.vstack([run.pred_xywh[:1], run.pred_xywh])
    late = SequenceRun("late", gt, pred, 100, 100, np.r_[0.0, run.confidence])
    s, ref = score_tracker([late]), score_tracker([run])
    assert s.ao == pytest.approx(ref.ao)  # the init frame (now frame 1) is dropped
    assert s.lt_f == pytest.approx(ref.lt_f)  # the init frame is VOT's empty region
    assert s.auc == pytest.approx(47 / 105)  # one more (absent, missed) frame of five

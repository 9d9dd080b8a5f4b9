"""OpenCV's trackers through our interface: the same boxes as OpenCV called directly."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest

from tirdtrack.core.boxes import box_iou
from tirdtrack.core.sequence import Sequence
from tirdtrack.io.dataset import open_sequence
from tirdtrack.track.opencv_trackers import MilTracker, NanoTracker, _rect, nanotrack_model_files
from tirdtrack.track.registry import TrackerSpec, build_tracker
from tirdtrack.track.runner import track_sequence

N_FRAMES = 25


def _head(seq: Sequence, n: int) -> Sequence:
    """The first ``n`` frames of ``seq``."""
    meta = dataclasses.replace(seq.meta, n_frames=n, t_ns=seq.meta.t_ns[:n])
    return Sequence(meta, seq.gt_xywh[:n], {m: seq._loaders[m] for m in seq.modalities})


@pytest.fixture(scope="module")
def birds(shared_data: Path):
    return _head(open_sequence(shared_data / "vottir_birds" / "birds"), N_FRAMES)


def _direct(make, seq, n: int) -> np.ndarray:
    """OpenCV's tracker fed the frames as 3-channel grey, integer rects in and out."""
    tracker = make()
    first = seq.load("tir", 0)
    h, w = first.shape
    tracker.init(cv2.cvtColor(first, cv2.COLOR_GRAY2BGR), _rect(seq.gt_xywh[0], w, h))
    boxes = [seq.gt_xywh[0]]
    for i in range(1, n):
        ok, rect = tracker.update(cv2.cvtColor(seq.load("tir", i), cv2.COLOR_GRAY2BGR))
        assert ok
        boxes.append(np.asarray(rect, np.float64))
    return np.array(boxes)


def _nano():
    params = cv2.TrackerNano_Params()
    backbone, head = nanotrack_model_files()
    params.backbone, params.neckhead = str(backbone), str(head)
    return cv2.TrackerNano_create(params)


def test_nanotrack_matches_opencv_and_follows_the_walker(birds) -> None:
    res = track_sequence(build_tracker(TrackerSpec("nanotrack")), birds)
    expected = _direct(_nano, birds, N_FRAMES)
    np.testing.assert_allclose(res.boxes_xywh[1:], expected[1:])
    assert np.all((res.confidence[1:] >= 0) & (res.confidence[1:] <= 1))
    # a real tracker on real thermal video: it keeps the right-hand walker over 1 s
    assert np.mean(box_iou(res.boxes_xywh[1:], birds.gt_xywh[1:N_FRAMES])) > 0.5


def test_mil_follows_the_walker(birds) -> None:
    # MIL samples at random from a generator OpenCV does not let us seed: no exact parity
    res = track_sequence(MilTracker(), _head(birds, 8))
    assert np.mean(box_iou(res.boxes_xywh[1:], birds.gt_xywh[1:8])) > 0.6
    assert np.all(res.confidence[1:] == 1.0)


def test_mil_starts_on_a_box_spanning_the_frame_height(birds) -> None:
    # a person close to the camera fills the frame's height (simulated test_0004 ego_motion, v3):
    # OpenCV's MIL asserts on such a box (no positive patch fits); ours shrinks it and tracks
    first = birds.load("tir", 0)
    h, w = first.shape
    full = (300, 0, 60, h)
    with pytest.raises(cv2.error):
        cv2.TrackerMIL_create().init(cv2.cvtColor(first, cv2.COLOR_GRAY2BGR), full)
    gt = birds.gt_xywh.copy()
    gt[0] = full
    seq = Sequence(birds.meta, gt, {m: birds._loaders[m] for m in birds.modalities})
    res = track_sequence(MilTracker(), _head(seq, 3))
    for box in res.boxes_xywh[1:]:
        assert box[0] >= 0 and box[1] >= 0
        assert box[0] + box[2] <= w and box[1] + box[3] <= h
        assert box[3] >= h - 8  # shrunk by a few pixels only, not to a sliver
    assert np.all(res.confidence[1:] == 1.0)


def test_mil_starts_on_a_tiny_box(birds) -> None:
    # a far person seen from above (simulated test_0011 elevated, v3: 2x4 px) hangs OpenCV's own
    # TrackerMIL::init; ours grows the box to 6 px a side and tracks
    gt = birds.gt_xywh.copy()
    gt[0] = (194.0, 63.0, 2.0, 4.0)
    seq = Sequence(birds.meta, gt, {m: birds._loaders[m] for m in birds.modalities})
    res = track_sequence(MilTracker(), _head(seq, 3))
    np.testing.assert_array_equal(res.boxes_xywh[1:, 2:], 6.0)  # MIL keeps the size it started on
    # and searches within its default 25 px window of the grown box (centre 195, 65)
    assert np.all(np.abs(res.boxes_xywh[1, :2] + 3 - (195, 65)) <= 25 + 1)


def test_rect_is_inside_the_image() -> None:
    assert _rect(np.array([-3.2, 5.5, 10.0, 4.2]), 20, 12) == (0, 5, 7, 5)
    assert _rect(np.array([19.5, 11.5, 3.0, 3.0]), 20, 12) == (18, 10, 2, 2)


def test_missing_onnx_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"missing\.onnx"):
        NanoTracker(tmp_path / "missing.onnx", tmp_path / "missing.onnx")

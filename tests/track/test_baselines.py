"""IdentityTracker and HotBlob on the tiny thermal world."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.boxes import box_iou
from tirdtrack.track.baselines import HotBlob, IdentityTracker
from tirdtrack.track.runner import track_sequence

from .blobworld import CAMERA, H, W, blob_sequence


def _in_image(boxes: np.ndarray) -> bool:
    return bool(
        np.all(np.isfinite(boxes))
        and np.all(boxes[:, :2] >= 0)
        and np.all(boxes[:, 0] + boxes[:, 2] <= W + 1e-9)
        and np.all(boxes[:, 1] + boxes[:, 3] <= H + 1e-9)
    )


def test_identity_repeats_first_box() -> None:
    seq = blob_sequence(8)
    res = track_sequence(IdentityTracker(), seq)
    np.testing.assert_array_equal(res.boxes_xywh, np.tile(seq.gt_xywh[0], (8, 1)))
    assert np.all(res.confidence == 1.0)
    assert np.all(res.time_s >= 0)


@pytest.mark.parametrize("threshold", ["init", "otsu"])
def test_hotblob_follows_the_walker(threshold: str) -> None:
    seq = blob_sequence(30)
    res = track_sequence(HotBlob(threshold=threshold), seq)
    iou = box_iou(res.boxes_xywh, seq.gt_xywh)
    assert _in_image(res.boxes_xywh)
    assert np.mean(iou[1:]) > 0.75, iou
    # the identity baseline loses the walker: it moves 1.5 px per frame
    ident = track_sequence(IdentityTracker(), seq)
    assert np.mean(box_iou(ident.boxes_xywh, seq.gt_xywh)[1:]) < 0.5


def test_hotblob_reports_lost_and_finds_the_target_again() -> None:
    seq = blob_sequence(30, gone=(14, 18))
    res = track_sequence(HotBlob(), seq)
    assert _in_image(res.boxes_xywh)
    assert np.all(res.confidence[14:18] < 0.1)  # absent: low confidence, box kept
    assert np.all(res.confidence[1:14] > 0.3)
    iou = box_iou(res.boxes_xywh[20:], seq.gt_xywh[20:])
    assert np.mean(iou) > 0.6, iou


def test_range_and_bearing_from_depth() -> None:
    seq = blob_sequence(6)
    res = track_sequence(HotBlob(), seq)
    # the walker's surface is at 3 m (localize may report the body centre a little behind it);
    # range is Euclidean along the box centre's ray
    b = res.boxes_xywh
    xn = (b[:, 0] + b[:, 2] / 2 - 0.5 - CAMERA.cx) / CAMERA.fx
    yn = (b[:, 1] + b[:, 3] / 2 - 0.5 - CAMERA.cy) / CAMERA.fy
    np.testing.assert_allclose(res.range_m, 3.0 * np.sqrt(1 + xn**2 + yn**2), rtol=0.05)
    # the walker starts left of the optical axis: negative bearing = atan2(x, z)
    np.testing.assert_allclose(res.bearing_rad, np.arctan(xn), atol=0.01)
    assert res.bearing_rad[0] < 0


def test_bad_init_box_is_rejected() -> None:
    seq = blob_sequence(2)
    with pytest.raises(ValueError, match="initial box"):
        HotBlob().initialize(seq.frame(0), np.array([1, 1, 0, 5.0]))
    with pytest.raises(ValueError, match="threshold"):
        HotBlob(threshold="median")

"""Box conversions, IoU and GIoU: hand-computed values, properties, numpy/torch agreement."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from tirdtrack.core import boxes as B

finite = st.floats(min_value=-500, max_value=500, allow_nan=False, allow_infinity=False)
size = st.floats(min_value=0.01, max_value=300, allow_nan=False, allow_infinity=False)
box_st = st.tuples(finite, finite, size, size)


def test_conversions_hand_values() -> None:
    b = np.array([10.0, 20.0, 30.0, 40.0])
    np.testing.assert_allclose(B.xywh_to_xyxy(b), [10, 20, 40, 60])
    np.testing.assert_allclose(B.xywh_to_cxcywh(b), [25, 40, 30, 40])
    np.testing.assert_allclose(B.cxcywh_to_xyxy([25, 40, 30, 40]), [10, 20, 40, 60])
    np.testing.assert_allclose(B.xyxy_to_cxcywh([10, 20, 40, 60]), [25, 40, 30, 40])
    np.testing.assert_allclose(B.normalize_box(b, 100, 200), [0.1, 0.1, 0.3, 0.2])
    np.testing.assert_allclose(B.convert_box(b, "xywh", B.BoxMode.CXCYWH), [25, 40, 30, 40])


@given(st.lists(box_st, min_size=1, max_size=8))
@settings(max_examples=50, deadline=None)
def test_conversion_round_trips(boxes: list) -> None:
    b = np.array(boxes)
    for mode in B.BoxMode:
        np.testing.assert_allclose(
            B.convert_box(B.convert_box(b, "xywh", mode), mode, "xywh"), b, rtol=1e-9, atol=1e-9
        )
    np.testing.assert_allclose(
        B.denormalize_box(B.normalize_box(b, 256, 192), 256, 192), b, rtol=1e-12, atol=1e-9
    )


def test_iou_hand_values() -> None:
    # 2x2 boxes overlapping in a 1x1 square: 1 / (4 + 4 - 1) = 1/7.
    assert B.box_iou([0, 0, 2, 2], [1, 1, 2, 2]) == pytest.approx(1 / 7)
    # Containment: 1x1 inside 2x2 → 1/4.
    assert B.box_iou([0, 0, 2, 2], [0.5, 0.5, 1, 1]) == pytest.approx(0.25)
    # Touching edges share no area.
    assert B.box_iou([0, 0, 1, 1], [1, 0, 1, 1]) == 0.0
    # Degenerate (zero-width) boxes: IoU 0, not NaN.
    assert B.box_iou([0, 0, 0, 5], [0, 0, 0, 5]) == 0.0
    # NaN (absent) propagates; callers decide.
    assert np.isnan(B.box_iou([np.nan] * 4, [0, 0, 1, 1]))


def test_giou_hand_values() -> None:
    # Disjoint 1x1 boxes at distance 1: union 2, enclosure 3x1 = 3 → 0 - (3-2)/3 = -1/3.
    assert B.box_giou([0, 0, 1, 1], [2, 0, 1, 1]) == pytest.approx(-1 / 3)
    # Overlapping 2x2 boxes: enclosure 3x3 = 9, union 7 → 1/7 - 2/9.
    assert B.box_giou([0, 0, 2, 2], [1, 1, 2, 2]) == pytest.approx(1 / 7 - 2 / 9)
    assert B.box_giou([0, 0, 0, 0], [0, 0, 0, 0]) == 0.0


@given(box_st, box_st)
@settings(max_examples=200, deadline=None)
def test_iou_properties(a: tuple, b: tuple) -> None:
    iou_ab, iou_ba = B.box_iou(a, b), B.box_iou(b, a)
    assert iou_ab == pytest.approx(iou_ba, abs=1e-12)
    assert 0.0 <= iou_ab <= 1.0 + 1e-12
    g = B.box_giou(a, b)
    assert g == pytest.approx(B.box_giou(b, a), abs=1e-12)
    assert -1.0 - 1e-12 <= g <= iou_ab + 1e-12
    assert B.box_iou(a, a) == pytest.approx(1.0)
    assert B.box_giou(a, a) == pytest.approx(1.0)


def test_batched_and_pairwise() -> None:
    a = np.array([[0, 0, 2, 2], [0, 0, 1, 1]], dtype=float)
    b = np.array([[1, 1, 2, 2], [0, 0, 1, 1], [5, 5, 1, 1]], dtype=float)
    m = B.box_iou_pairwise(a, b)
    assert m.shape == (2, 3)
    np.testing.assert_allclose(m, [[1 / 7, 0.25, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(B.box_iou(a, b[:2]), [1 / 7, 1.0])


@given(st.lists(st.tuples(box_st, box_st), min_size=1, max_size=16))
@settings(max_examples=50, deadline=None)
def test_torch_matches_numpy(pairs: list) -> None:
    a = np.array([p[0] for p in pairs])
    b = np.array([p[1] for p in pairs])
    ta = torch.tensor(B.xywh_to_xyxy(a), dtype=torch.float64)
    tb = torch.tensor(B.xywh_to_xyxy(b), dtype=torch.float64)
    np.testing.assert_allclose(B.torch_box_iou(ta, tb, eps=0).numpy(), B.box_iou(a, b), atol=1e-9)
    np.testing.assert_allclose(B.torch_box_giou(ta, tb, eps=0).numpy(), B.box_giou(a, b), atol=1e-9)


def test_torch_giou_has_gradients() -> None:
    pred = torch.tensor([[0.1, 0.1, 0.5, 0.6]], requires_grad=True)
    gt = torch.tensor([[0.2, 0.2, 0.6, 0.7]])
    loss = (1 - B.torch_box_giou(pred, gt)).sum()
    loss.backward()
    assert pred.grad is not None and torch.all(torch.isfinite(pred.grad))
    assert float(pred.grad.abs().sum()) > 0


def test_clip_and_validity() -> None:
    np.testing.assert_allclose(B.clip_box_xywh([-10, -5, 30, 20], 100, 50), [0, 0, 20, 15])
    np.testing.assert_allclose(B.clip_box_xywh([90, 40, 30, 20], 100, 50), [90, 40, 10, 10])
    out = B.clip_box_xywh([200, 200, 5, 5], 100, 50, min_size=1)
    assert out[2] >= 1 and out[3] >= 1 and out[0] + out[2] <= 100
    v = B.is_valid_box_xywh([[1, 2, 3, 4], [3, 4, -1, 5], [np.nan] * 4, [0, 0, 0, 1]])
    assert v.tolist() == [True, False, False, False]

"""Depth completion: metric, beam-aware kernels beat the IP-Basic baseline on an exact scene."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.convert.completion import (
    beam_gap_px,
    complete_depth,
    complete_depth_guided,
    ip_basic_fast,
    sparse_with_mask,
)
from tirdtrack.convert.projection import points_to_depth
from tirdtrack.convert.synthetic import R_CAM_LIDAR, Cylinder, RoomScene
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform

CAM = PinholeCamera.from_fov(256, 192, 50.0)
T = RigidTransform(R_CAM_LIDAR, [0.0, -0.05, -0.03])


@pytest.fixture(scope="module")
def scene():
    person = Cylinder(5.0, 0.4)
    sc = RoomScene(front_m=14.0, people=(person,))
    pts, _ = sc.lidar_points()
    sparse = points_to_depth(pts, CAM, T)
    return sc, sparse, sc.dense_depth(CAM, T), sc.person_box(person, CAM, T)


def test_beam_gap_matches_reference() -> None:
    # §3.3: ~9.6 px between VLP-16 scanlines at 256×192, 50° HFOV.
    assert beam_gap_px(CAM) == pytest.approx(274.5 * np.tan(np.deg2rad(2.0)), rel=1e-3)


def test_constant_wall_is_filled_exactly() -> None:
    d = np.zeros((96, 128), np.float32)
    d[5::10, ::2] = 7.25
    for out in (complete_depth(d), ip_basic_fast(d)):
        assert out.dtype == np.float32
        assert np.allclose(out, 7.25, atol=1e-5)


def test_floor_extrapolation_is_exact_in_inverse_depth() -> None:
    # Floor: 1/Z linear in the row. Scanlines at rows 100, 110, ..., 150; rows below are empty.
    H, W = 192, 64
    rows = np.arange(H, dtype=np.float64)
    inv_true = 0.01 * (rows - 90.0)  # horizon at row 90
    d = np.zeros((H, W), np.float32)
    d[100:151:10, :] = (1.0 / inv_true[100:151:10])[:, None]
    out = complete_depth(d, min_depth_m=0.1)
    truth = (1.0 / inv_true[151:])[:, None]
    np.testing.assert_allclose(out[151:], np.broadcast_to(truth, (H - 151, W)), rtol=1e-4)
    # IP-Basic has no bottom extrapolation: its fills copy the last line's 1/0.6 m down.
    assert ip_basic_fast(d)[160, 5] == pytest.approx(1.0 / 0.6, rel=1e-3)


def test_metric_not_rescaled_per_frame() -> None:
    d = np.zeros((64, 64), np.float32)
    d[::10, ::2] = 3.0
    d[30:, 32:] = np.where(d[30:, 32:] > 0, 9.0, 0.0)
    a = complete_depth(d)
    b = complete_depth(np.where(d == 9.0, 20.0, d).astype(np.float32))
    # The 3 m part is unaffected by the far part's value.
    np.testing.assert_array_equal(a[:20, :20], b[:20, :20])
    assert a[:20, :20].max() == pytest.approx(3.0)


def test_beats_ip_basic_by_30_percent_rmse(scene) -> None:
    _, sparse, truth, box = scene
    m = truth > 0
    ours = complete_depth(sparse, beam_gap=beam_gap_px(CAM))
    base = ip_basic_fast(sparse)
    rmse = lambda x: float(np.sqrt(np.mean((x[m] - truth[m]) ** 2)))  # noqa: E731
    assert rmse(ours) <= 0.7 * rmse(base)
    x, y, w, h = box.astype(int)
    inbox = np.zeros_like(m)
    inbox[y : y + h, x : x + w] = True
    mae_box = float(np.mean(np.abs(ours[inbox] - truth[inbox])))
    assert mae_box < float(np.mean(np.abs(base[inbox] - truth[inbox])))
    # The person's own pixels (truth < 6 m inside the box) are recovered to a few cm median.
    person = inbox & (truth < 6.0)
    assert np.median(np.abs(ours[person] - truth[person])) < 0.05


def test_sparse_with_mask_and_bad_input() -> None:
    d = np.zeros((4, 5), np.float32)
    d[1, 2] = 3.0
    sp, mask = sparse_with_mask(d)
    assert mask.sum() == 1 and mask[1, 2] and sp[1, 2] == 3.0
    with pytest.raises(ValueError, match="NaN"):
        complete_depth(np.full((4, 4), np.nan, np.float32))
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        complete_depth(np.zeros((4, 4, 1), np.float32))


def test_guided_interpolation_is_exact_on_a_plane() -> None:
    # A tilted plane: 1/Z affine in (u, v). Scanlines every 10 rows, every column.
    H, W = 96, 64
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    inv_true = 0.1 + 0.002 * u + 0.003 * v
    d = np.zeros((H, W), np.float32)
    d[3::10] = (1.0 / inv_true[3::10]).astype(np.float32)
    out = complete_depth_guided(d, None, beam_gap=10)
    np.testing.assert_allclose(out[3:84], 1.0 / inv_true[3:84], rtol=1e-4)


def test_guide_places_the_edge_between_scanlines() -> None:
    # A warm person (depth 3 m, guide 200) whose top edge lies at row 26, between scanlines at
    # rows 20 (wall, 8 m, guide 50) and 30 (person). The midpoint split would put it at row 25.
    H, W = 60, 20
    truth = np.full((H, W), 8.0, np.float32)
    truth[26:] = 3.0
    guide = np.where(truth < 5, 200, 50).astype(np.uint16)
    d = np.zeros((H, W), np.float32)
    d[[10, 20, 30, 40, 50]] = truth[[10, 20, 30, 40, 50]]
    guided = complete_depth_guided(d, guide, beam_gap=10)
    np.testing.assert_array_equal(guided[15:45], truth[15:45])
    plain = complete_depth_guided(d, None, beam_gap=10)
    assert (plain[15:45] != truth[15:45]).sum() == W  # row 25 goes to the wrong side
    with pytest.raises(ValueError, match="guide shape"):
        complete_depth_guided(d, guide[:10], beam_gap=10)


def test_guided_beats_morphological_on_the_scene(scene) -> None:
    _, sparse, truth, _ = scene
    m = truth > 0
    a = complete_depth_guided(sparse, None, beam_gap=beam_gap_px(CAM))
    b = ip_basic_fast(sparse)
    assert np.sqrt(np.mean((a[m] - truth[m]) ** 2)) < 0.7 * np.sqrt(np.mean((b[m] - truth[m]) ** 2))

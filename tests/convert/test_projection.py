"""Projection, z-buffer, range limits, distortion and the parallax filter."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.convert.projection import (
    depth_to_points,
    parallax_occluded,
    points_to_depth,
    project_points,
)
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform

# LiDAR x-forward/y-left/z-up → camera x-right/y-down/z-forward.
R_CAM_LIDAR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def _cam() -> PinholeCamera:
    return PinholeCamera(200.0, 200.0, 127.5, 95.5, 256, 192)


def test_single_point_lands_on_hand_computed_pixel() -> None:
    # Lidar (5, 1, 0.5) → camera (-1, -0.5, 5): u = 127.5 - 40 = 87.5 → col 88; v = 95.5 - 20 = 75.5
    # → row 76 (floor(u + 0.5), OpenCV centres).
    T = RigidTransform(R_CAM_LIDAR, np.zeros(3))
    d = points_to_depth(np.array([[5.0, 1.0, 0.5]]), _cam(), T)
    assert d.dtype == np.float32 and d.shape == (192, 256)
    assert list(zip(*np.nonzero(d), strict=True)) == [(76, 88)]
    assert d[76, 88] == pytest.approx(5.0)


def test_depth_is_camera_z_not_range() -> None:
    T = RigidTransform(R_CAM_LIDAR, np.zeros(3))
    # camera point (1, 0, 4): range 4.12, z 4.
    d = points_to_depth(np.array([[4.0, -1.0, 0.0]]), _cam(), T)
    assert d.max() == pytest.approx(4.0)


def test_zbuffer_nearest_wins_regardless_of_order() -> None:
    T = RigidTransform(R_CAM_LIDAR, np.zeros(3))
    pts = np.array([[10.0, 0, 0], [5.0, 0, 0], [7.0, 0, 0], [20.0, 0, 0]])
    for perm in ([0, 1, 2, 3], [3, 2, 1, 0], [1, 3, 0, 2]):
        proj = project_points(pts[perm], _cam(), T)
        assert len(proj) == 1
        assert proj.depth_m[0] == pytest.approx(5.0)
        assert perm[int(proj.index[0])] == 1


def test_range_limits_and_behind_camera() -> None:
    T = RigidTransform(R_CAM_LIDAR, np.zeros(3))
    pts = np.array([[0.5, 0, 0], [50.0, 0.3, 0], [150.0, 0.6, 0], [-5.0, 0, 0]])
    d = points_to_depth(pts, _cam(), T, min_range_m=0.9, max_range_m=100.0)
    assert np.count_nonzero(d) == 1 and d.max() == pytest.approx(50.0)


def test_nan_points_are_rejected_with_row() -> None:
    pts = np.array([[1.0, 2.0, 3.0], [np.nan, 0, 0]])
    with pytest.raises(ValueError, match="row 1"):
        points_to_depth(pts, _cam(), RigidTransform.identity())


def test_empty_cloud_gives_empty_image() -> None:
    d = points_to_depth(np.zeros((0, 3)), _cam(), RigidTransform.identity())
    assert d.shape == (192, 256) and not d.any()


def test_distortion_matches_camera_project_and_round_trips() -> None:
    cam = PinholeCamera(180.0, 182.0, 128.3, 94.1, 256, 192, dist=(-0.3, 0.1, 0.001, -0.002, 0.0))
    rng = np.random.default_rng(1)
    pts_cam = np.stack(
        [rng.uniform(-4, 4, 3000), rng.uniform(-3, 3, 3000), rng.uniform(3, 8, 3000)], axis=1
    )
    T = RigidTransform.identity()
    proj = project_points(pts_cam, cam, T)
    uv, valid = cam.project(pts_cam[proj.index])
    assert valid.all()
    col, row = cam.pixel_index(uv)
    np.testing.assert_array_equal(col, proj.cols)
    np.testing.assert_array_equal(row, proj.rows)
    # Back-projection of the pixel centres lands within half a pixel (plus the distortion's
    # local stretch) of the original rays, at the original depth.
    depth = proj.to_image(cam.height, cam.width)
    assert depth_to_points(depth, cam).shape[0] == len(proj)
    uv_c = np.stack([proj.cols, proj.rows], axis=1).astype(np.float64)
    back = cam.unproject(uv_c, proj.depth_m.astype(np.float64))
    orig = pts_cam[proj.index]
    np.testing.assert_allclose(back[:, 2], orig[:, 2], rtol=1e-6)
    ray_err = np.abs(back[:, :2] / back[:, 2:] - orig[:, :2] / orig[:, 2:])
    assert ray_err.max() < 1.0 / cam.fx


def test_far_off_axis_points_do_not_fold_back_with_strong_distortion() -> None:
    # k1 < 0 makes the polynomial fold: x_n = 3.4 (73.6° off axis) distorts to
    # 3.4·(1 − 0.1·3.4²) = −0.53, i.e. u ≈ 48 inside the image, on the wrong side.
    cam = PinholeCamera(150.0, 150.0, 127.5, 95.5, 256, 192, dist=(-0.1, 0.0, 0.0, 0.0, 0.0))
    pt = np.array([[6.8, 0.0, 2.0]])
    _, fold_valid = cam.project(pt)
    assert fold_valid[0], "precondition: the raw polynomial folds this point into the image"
    assert not points_to_depth(pt, cam, RigidTransform.identity()).any()


def test_parallax_filter_removes_bleeding_background_only() -> None:
    # Camera at the origin, LiDAR 0.2 m to its right (camera x). A strip at z = 4 m spanning
    # x ∈ [-0.5, 0.5] in front of a wall at z = 20 m; the LiDAR scans one row at 0.4° steps.
    # Its rays grazing the strip's right edge reach the wall at x = 0.2 + 0.3·5 = 1.7 m, so the
    # wall band x ∈ [1.7, 2.5] m is seen by the LiDAR but hidden from the camera (x/z < 0.5/4);
    # in the image it lands inside the strip (cols 145–152). Wall beside the left edge
    # (x < −3.3 m) and right of the right edge (x > 2.5 m) is truly visible.
    cam = PinholeCamera(200.0, 200.0, 127.5, 95.5, 256, 192)
    T_cam_lidar = RigidTransform(np.eye(3), [0.2, 0.0, 0.0])
    ang = np.deg2rad(np.arange(-30.0, 30.0, 0.4))
    dirs = np.stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)], axis=1)
    x_at_strip = 0.2 + dirs[:, 0] * 4.0 / dirs[:, 2]
    on_strip = np.abs(x_at_strip) <= 0.5
    scale = np.where(on_strip, 4.0, 20.0) / dirs[:, 2]
    pts = dirs * scale[:, None]
    raw = project_points(pts, cam, T_cam_lidar)
    fg_cols = raw.cols[raw.depth_m < 5]
    # Hidden wall points that have strip samples on both sides (the one at the very edge pixel
    # has no strip sample beside it and is ambiguous within pixel rounding).
    bleed = (raw.depth_m > 10) & (raw.cols > fg_cols.min()) & (raw.cols < fg_cols.max())
    assert bleed.sum() >= 2, "precondition: wall points bleed into the strip's silhouette"
    occ = parallax_occluded(raw, cam, T_cam_lidar.t)
    assert occ[bleed].all()
    assert not occ[raw.depth_m < 5].any()
    visible = (raw.depth_m > 10) & ~bleed
    assert visible.sum() > 50 and not occ[visible].any()
    filt = points_to_depth(pts, cam, T_cam_lidar, parallax_filter=True)
    assert np.count_nonzero(filt) == len(raw) - int(occ.sum())
    # Zero baseline: nothing is hidden.
    assert not parallax_occluded(raw, cam, np.zeros(3)).any()


def test_parallax_axis_aligned_and_general_kernels_agree() -> None:
    # The rectangle fast path (baseline along an image axis) and the general segment kernel must
    # give the same segment minima; compare on a random sparse image.
    from tirdtrack.convert.projection import _ray_kernel, _SegmentMin

    rng = np.random.default_rng(3)
    img = np.where(rng.random((40, 50)) < 0.3, rng.uniform(1, 20, (40, 50)), np.inf)
    img = img.astype(np.float32)
    import cv2

    for direction in (
        np.array([1.0, 0.0]),
        np.array([-1.0, 0.0]),
        np.array([0.0, 1.0]),
        np.array([0.0, -1.0]),
    ):
        for r in (1, 3, 6):
            fast = _SegmentMin(img, direction)(r)
            slow = cv2.erode(
                img, _ray_kernel(direction, r), borderType=cv2.BORDER_CONSTANT, borderValue=np.inf
            )
            np.testing.assert_array_equal(fast, slow)


def test_parallax_filter_with_oblique_baseline() -> None:
    # LiDAR to the right and 5 cm below the camera: the general (oblique) kernel is used.
    cam = PinholeCamera(200.0, 200.0, 127.5, 95.5, 256, 192)
    T_cam_lidar = RigidTransform(np.eye(3), [0.2, 0.05, 0.0])
    ang = np.deg2rad(np.arange(-30.0, 30.0, 0.4))
    dirs = np.stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)], axis=1)
    x_at_strip = 0.2 + dirs[:, 0] * 4.0 / dirs[:, 2]
    scale = np.where(np.abs(x_at_strip) <= 0.5, 4.0, 20.0) / dirs[:, 2]
    pts = dirs * scale[:, None]
    raw = project_points(pts, cam, T_cam_lidar)
    fg_cols = raw.cols[raw.depth_m < 5]
    bleed = (raw.depth_m > 10) & (raw.cols > fg_cols.min()) & (raw.cols < fg_cols.max())
    assert bleed.sum() >= 2
    occ = parallax_occluded(raw, cam, T_cam_lidar.t)
    assert occ[bleed].all() and not occ[raw.depth_m < 5].any()


def test_kitti_frame_points_in_view_and_fill(shared_data) -> None:
    # shared/data/README.md: ~20,300 LiDAR points fall inside the 1224x370 image (~4.5 % fill);
    # the reference counts 20,259 points on 20,209 distinct pixels (the z-buffer keeps one each).
    from tirdtrack.io.calibration import read_kitti_calib
    from tirdtrack.io.pointcloud import read_kitti_bin

    root = shared_data / "kitti_000000"
    calib = read_kitti_calib(root / "calib.txt", 1224, 370)
    xyz = read_kitti_bin(root / "velodyne.bin").xyz
    _, valid = calib.camera.project(calib.T_cam_lidar.apply(xyz))
    assert abs(int(valid.sum()) - 20_259) <= 30
    proj = project_points(xyz, calib.camera, calib.T_cam_lidar, min_range_m=0.0, max_range_m=1e3)
    assert abs(len(proj) - 20_209) <= 30
    assert len(proj) / (1224 * 370) == pytest.approx(0.0446, abs=0.001)
    d = proj.to_image(370, 1224)
    assert d[d > 0].min() > 4.0 and d.max() < 81.0  # HDL-64E returns in front of the camera

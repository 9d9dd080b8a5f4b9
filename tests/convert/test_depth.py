"""The one cloud → depth pipeline: hand-computed pixels, nearest return, range clip, modes, and
that the simulator's depth maps are its output."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.convert.completion import beam_gap_px, complete_depth, complete_depth_guided
from tirdtrack.convert.depth import DepthOptions, cloud_to_depth
from tirdtrack.convert.projection import points_to_depth
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.depth import MAX_STORABLE_RANGE_M
from tirdtrack.core.transforms import RigidTransform

# LiDAR x-forward/y-left/z-up → camera x-right/y-down/z-forward.
R_CAM_LIDAR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
CAM = PinholeCamera(100.0, 100.0, 9.5, 7.5, 20, 16)
T = RigidTransform(R_CAM_LIDAR, np.zeros(3))


def test_three_points_hand_computed_nearest_wins() -> None:
    pts = np.array(
        [
            [5.0, 0.0, 0.0],  # camera (0, 0, 5): u = 9.5, v = 7.5 → pixel (row 8, col 10)
            [2.0, 0.0, 0.0],  # same pixel, nearer: wins the z-buffer
            [4.0, -0.2, 0.1],  # camera (0.2, -0.1, 4): u = 14.5 → col 15, v = 5.0 → row 5
            [0.5, 0.0, 0.0],  # nearer still on (8, 10) but inside the 0.9 m blind zone
            [-3.0, 0.0, 0.0],  # behind the camera
        ]
    )
    got = cloud_to_depth(pts, CAM, T, DepthOptions(parallax_filter=False))
    d = got.depth_m
    assert d.dtype == np.float32 and d.shape == (16, 20)
    assert sorted(zip(*np.nonzero(d), strict=True)) == [(5, 15), (8, 10)]
    assert d[8, 10] == 2.0 and d[5, 15] == 4.0
    # the returns behind the image, with the rows of the input they came from
    assert sorted(got.returns.index.tolist()) == [1, 2]
    assert len(got.returns) == np.count_nonzero(d)


def test_range_limits_and_clip_to_max_range() -> None:
    # Camera 0.5 m behind the LiDAR: a return 2.8 m from the LiDAR is 3.3 m deep, clipped to 3.
    T_back = RigidTransform(R_CAM_LIDAR, np.array([0.0, 0.0, 0.5]))
    pts = np.array([[2.8, 0.0, 0.0], [3.2, -0.2, 0.1]])  # the second is beyond max_range_m
    opts = DepthOptions(max_range_m=3.0, parallax_filter=False)
    d = cloud_to_depth(pts, CAM, T_back, opts).depth_m
    assert np.count_nonzero(d) == 1 and d[8, 10] == 3.0
    # the sparse image before the clip is the projection's
    assert points_to_depth(pts, CAM, T_back, max_range_m=3.0)[8, 10] == pytest.approx(3.3)


def test_completion_modes_complete_the_sparse_image() -> None:
    cam = PinholeCamera.from_fov(64, 48, 50.0)
    az = np.deg2rad(np.arange(-30, 30, 0.4))
    el = np.deg2rad(np.arange(-15.0, 16.0, 2.0))
    A, E = np.meshgrid(az, el)
    dirs = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], -1).reshape(-1, 3)
    pts = dirs * (6.0 / dirs[:, :1])  # a wall 6 m ahead
    sparse = points_to_depth(pts, cam, T, parallax_filter=True)
    gap = beam_gap_px(cam, 2.0)
    guide = np.tile(np.arange(64, dtype=np.uint16) * 10 + 3000, (48, 1))
    completed = cloud_to_depth(pts, cam, T, DepthOptions(mode="completed"))
    guided = cloud_to_depth(pts, cam, T, DepthOptions(mode="guided"), guide)
    np.testing.assert_array_equal(completed.depth_m, complete_depth(sparse, beam_gap=gap))
    np.testing.assert_array_equal(
        guided.depth_m, complete_depth_guided(sparse, guide, beam_gap=gap)
    )
    assert np.count_nonzero(completed.depth_m) == 48 * 64 > 2 * np.count_nonzero(sparse)
    with pytest.raises(ValueError, match="64x48 thermal guide, got none"):
        cloud_to_depth(pts, cam, T, DepthOptions(mode="guided"))
    with pytest.raises(ValueError, match="got 10x48"):
        cloud_to_depth(pts, cam, T, DepthOptions(mode="guided"), guide[:, :10])


def test_options_are_checked() -> None:
    with pytest.raises(ValueError, match="sparse, completed or guided"):
        DepthOptions(mode="dense")
    DepthOptions(max_range_m=100.0)  # the simulator's LiDAR range is fine in memory
    with pytest.raises(ValueError, match="uint16 mm"):
        DepthOptions(max_range_m=70.0).check_storable()


def test_simulator_depth_is_the_pipelines() -> None:
    from tirdtrack.sim.scenarios import build_scenario
    from tirdtrack.sim.simulator import Simulator

    sim = Simulator(build_scenario("walk", 3, 0.2), seed=3)
    L = sim.rig.lidar
    # the VLP-16 reaches 100 m; the depth image keeps what uint16 mm stores (65 m)
    assert L.max_range_m == 100.0
    assert sim.depth_options == DepthOptions(
        "sparse", L.min_range_m, MAX_STORABLE_RANGE_M, sim.rig.parallax_filter
    )
    f = sim.frame(1)
    want = cloud_to_depth(f.lidar_xyz, sim.camera, sim.T_cam_lidar, sim.depth_options).depth_m
    np.testing.assert_array_equal(f.depth_m, want)
    assert np.count_nonzero(want) > 100

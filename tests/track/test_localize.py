"""Target range/bearing: real KITTI pedestrian and hand-built scenes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.convert.projection import points_to_depth
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.io.calibration import read_kitti_calib
from tirdtrack.io.pointcloud import read_kitti_bin
from tirdtrack.track.localize import localize


def test_kitti_pedestrian_not_the_median(shared_data: Path) -> None:
    root = shared_data / "kitti_000000"
    calib = read_kitti_calib(root / "calib.txt", 1224, 370)
    pc = read_kitti_bin(root / "velodyne.bin")
    depth = points_to_depth(pc.xyz, calib.camera, calib.T_cam_lidar)
    # Label: box 712.40,143.00,810.73,307.92; bottom-centre (1.84, 1.47, 8.41) m, height 1.89 m.
    box = np.array([712.40, 143.00, 810.73 - 712.40, 307.92 - 143.00])
    patch = depth[143:308, 712:811]
    assert np.median(patch[patch > 0]) == pytest.approx(12.2, abs=0.1)  # the trap
    loc = localize(box, depth, calib.camera)
    assert loc.depth_m == pytest.approx(8.41, abs=0.3)
    centre = np.array([1.84, 1.47 - 1.89 / 2, 8.41])
    assert loc.range_m == pytest.approx(float(np.linalg.norm(centre)), abs=0.3)
    assert loc.bearing_rad == pytest.approx(math.atan2(1.84, 8.41), abs=0.02)
    assert loc.n_support > 100
    # Same answer through a bare K.
    assert localize(box, depth, calib.camera.K).depth_m == pytest.approx(loc.depth_m)


def _scene(person_z: float, wall_z: float, cam: PinholeCamera, box: tuple[int, int, int, int]):
    x, y, w, h = box
    d = np.zeros((cam.height, cam.width), np.float32)
    d[::10, :] = wall_z
    # Person silhouette: the middle 30 % of the box's columns, every 10th row (16-beam style).
    d[y : y + h : 10, x + int(0.35 * w) : x + int(0.65 * w)] = person_z
    return d


def test_person_in_front_of_wall_dominated_by_background() -> None:
    cam = PinholeCamera(274.5, 274.5, 127.5, 95.5, 256, 192)
    box = (100, 40, 40, 120)
    d = _scene(4.0, 9.0, cam, box)
    # Background fills more pixels than the person here: the median is the wall.
    inside = d[40:160, 100:140]
    assert np.median(inside[inside > 0]) == 9.0
    loc = localize(np.array(box, float), d, cam.K, body_half_depth_m=0.0)
    assert loc.depth_m == pytest.approx(4.0)
    # Box centre u = 120 - 0.5 = 119.5 → x = (119.5 - 127.5) / 274.5 * 4 (left of axis: negative).
    assert loc.xyz_cam[0] == pytest.approx(-8 / 274.5 * 4.0)
    # Default: the body centre, 0.10 m behind the visible surface.
    assert localize(np.array(box, float), d, cam.K).depth_m == pytest.approx(4.1)
    assert loc.bearing_rad < 0
    assert loc.range_m == pytest.approx(float(np.linalg.norm(loc.xyz_cam)))


def test_stray_near_return_is_ignored() -> None:
    cam = PinholeCamera(274.5, 274.5, 127.5, 95.5, 256, 192)
    box = (100, 40, 40, 120)
    d = _scene(6.0, 15.0, cam, box)
    d[100, 120] = 1.5  # one rain drop / dust return at the box centre
    assert localize(np.array(box, float), d, cam.K).depth_m == pytest.approx(6.1)


def test_empty_box_and_nan_box_are_invalid() -> None:
    d = np.zeros((50, 60), np.float32)
    loc = localize(np.array([5.0, 5.0, 10.0, 10.0]), d, np.eye(3))
    assert not loc.valid and loc.n_support == 0 and math.isnan(loc.range_m)
    assert not localize(np.full(4, np.nan), d, np.eye(3)).valid
    assert not localize(np.array([100.0, 5.0, 10.0, 10.0]), d, np.eye(3)).valid


def test_simulated_people_within_10_m() -> None:
    # Issue 4: median range error <= 0.15 m for people within 10 m on simulated sequences
    # (benchmarks/localize_accuracy.py runs all scenarios; this is one short sequence).
    from tirdtrack.sim.scenarios import build_scenario
    from tirdtrack.sim.simulator import Simulator

    sim = Simulator(build_scenario("approach_recede", 2, 2.0), seed=2)
    errs = []
    for i in range(0, 50, 6):
        f = sim.frame(i)
        truth = float(np.linalg.norm(f.target_xyz_cam))
        if not np.all(np.isfinite(f.box_xywh)) or f.visible_fraction < 0.5 or truth > 10:
            continue
        loc = localize(f.box_xywh, f.depth_m, sim.camera)
        errs.append(abs(loc.range_m - truth))
    assert len(errs) >= 4
    assert np.median(errs) <= 0.15


def test_kitti_robust_to_loose_and_shifted_boxes(shared_data: Path) -> None:
    # A tracker's box is not the label: shift by up to 15 % and scale 0.8-1.4x.
    root = shared_data / "kitti_000000"
    calib = read_kitti_calib(root / "calib.txt", 1224, 370)
    depth = points_to_depth(
        read_kitti_bin(root / "velodyne.bin").xyz, calib.camera, calib.T_cam_lidar
    )
    box = np.array([712.40, 143.00, 810.73 - 712.40, 307.92 - 143.00])
    rng = np.random.default_rng(0)
    for _ in range(30):
        s = rng.uniform(0.8, 1.4)
        dx, dy = rng.uniform(-0.15, 0.15, 2) * box[2:]
        w, h = box[2] * s, box[3] * s
        b = np.array([box[0] + box[2] / 2 + dx - w / 2, box[1] + box[3] / 2 + dy - h / 2, w, h])
        assert localize(b, depth, calib.camera).depth_m == pytest.approx(8.41, abs=0.3)


def test_prior_keeps_the_tracked_person_behind_an_occluder() -> None:
    cam = PinholeCamera(274.5, 274.5, 127.5, 95.5, 256, 192)
    box = (100, 40, 40, 120)
    d = _scene(6.0, 15.0, cam, box)
    # A second person at 3 m covers the left half of the box.
    d[40:160:10, 100:120] = 3.0
    assert localize(np.array(box, float), d, cam.K).depth_m == pytest.approx(3.1)
    loc = localize(np.array(box, float), d, cam.K, prior_depth_m=6.0)
    assert loc.depth_m == pytest.approx(6.1)

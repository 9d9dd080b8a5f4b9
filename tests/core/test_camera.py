"""Pinhole camera: projection hand values, distortion parity with OpenCV, unproject round trip."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tirdtrack.core.camera import PinholeCamera

DIST = (-0.12, 0.03, 0.001, -0.0015, 0.002)


def test_project_hand_value() -> None:
    cam = PinholeCamera(200.0, 210.0, 128.0, 96.0, 256, 192)
    uv, valid = cam.project([[1.0, -0.5, 4.0], [0.0, 0.0, -1.0], [100.0, 0.0, 1.0]])
    np.testing.assert_allclose(uv[0], [128 + 200 * 0.25, 96 - 210 * 0.125])
    assert valid.tolist() == [True, False, False]
    assert np.isnan(uv[1]).all()


def test_distortion_matches_opencv() -> None:
    cam = PinholeCamera(220.0, 220.0, 127.5, 95.5, 256, 192, DIST)
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(-1.5, 1.5, 200), rng.uniform(-1, 1, 200), rng.uniform(2, 8, 200)]
    ours, _ = cam.project(pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, np.array(DIST))
    np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6)
    # Undistortion agrees with cv2.undistortPoints (P = K keeps pixel units).
    und = cam.undistort_points(ours)
    ref_und = cv2.undistortPoints(ours.reshape(-1, 1, 2), cam.K, np.array(DIST), P=cam.K)
    np.testing.assert_allclose(und, ref_und.reshape(-1, 2), atol=1e-4)


def test_unproject_round_trip() -> None:
    cam = PinholeCamera.from_fov(256, 192, 50.0, DIST)
    rng = np.random.default_rng(2)
    z = rng.uniform(1, 10, 100)
    pts = np.c_[rng.uniform(-0.4, 0.4, 100) * z, rng.uniform(-0.3, 0.3, 100) * z, z]
    uv, valid = cam.project(pts)
    assert valid.all()
    np.testing.assert_allclose(cam.unproject(uv, pts[:, 2]), pts, atol=1e-6)


def test_from_fov_and_validation() -> None:
    cam = PinholeCamera.from_fov(256, 192, 50.0)
    assert cam.fx == pytest.approx(128 / np.tan(np.deg2rad(25)))
    rays = cam.ray_directions()
    assert rays.shape == (192, 256, 3)
    with pytest.raises(ValueError, match="focal"):
        PinholeCamera(-1.0, 1.0, 10, 10, 20, 20)
    with pytest.raises(ValueError, match="principal point"):
        PinholeCamera(100.0, 100.0, 500, 10, 256, 192)
    assert PinholeCamera.from_dict(cam.to_dict()) == cam

"""The analytic check scene agrees with projection (sparse LiDAR ⊂ dense truth)."""

from __future__ import annotations

import numpy as np

from tirdtrack.convert.projection import points_to_depth
from tirdtrack.convert.synthetic import R_CAM_LIDAR, Cylinder, RoomScene, vlp16_directions
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform


def test_vlp16_sweep_geometry() -> None:
    dirs, ring = vlp16_directions(0.2)
    assert dirs.shape == (16 * 1800, 3) and ring.max() == 15
    el = np.rad2deg(np.arcsin(dirs[:, 2]))
    np.testing.assert_allclose(el[ring == 0], -15.0)
    np.testing.assert_allclose(el[ring == 15], 15.0)


def test_sparse_depth_agrees_with_dense_truth() -> None:
    cam = PinholeCamera.from_fov(256, 192, 50.0)
    T = RigidTransform(R_CAM_LIDAR, [0.0, 0.0, 0.0])
    sc = RoomScene(people=(Cylinder(4.0, 0.0),))
    pts, _ = sc.lidar_points()
    sparse = points_to_depth(pts, cam, T)
    dense = sc.dense_depth(cam, T)
    m = sparse > 0
    # §3.3: about 4,000 points of a 10 Hz sweep in view, ~6-8 % fill.
    assert 0.05 < m.mean() < 0.09
    # Same viewpoint: a LiDAR point and the pixel-centre ray differ by < half a pixel's footprint.
    rel = np.abs(sparse[m] - dense[m]) / dense[m]
    assert np.median(rel) < 0.01

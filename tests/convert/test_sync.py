"""Time sync by per-point firing times, clock offset, fallback to stamps, deskew."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.convert.sync import (
    Trajectory,
    estimate_rotation_period_ns,
    sync_error_stats,
    sync_points,
)
from tirdtrack.io.pointcloud import PointCloud

P = 100_000_000  # 10 Hz


def _sweeps(n: int, t0: int = 0, with_times: bool = True) -> list[PointCloud]:
    """Sweeps of 360 points, one per degree; azimuth a is fired at t0 + k·P + a/360·P.

    The stamp is the sweep's last firing (ROS driver convention), times relative to it.
    """
    az = np.arange(360)
    out = []
    for k in range(n):
        t_abs = t0 + k * P + az * (P // 360)
        stamp = int(t_abs[-1])
        xyz = np.stack([np.cos(np.deg2rad(az)), np.sin(np.deg2rad(az)), np.zeros(360)], 1)
        time_s = (t_abs - stamp) * 1e-9 if with_times else None
        out.append(PointCloud(xyz.astype(np.float32), None, None, time_s, stamp))
    return out


def test_window_holds_each_direction_once_and_nearest() -> None:
    clouds = _sweeps(5)
    frames = np.array([150_000_000, 230_000_000, 310_000_000])
    res = list(sync_points(frames, iter(clouds), rotation_period_ns=P))
    assert [r.frame_index for r in res] == [0, 1, 2]
    for r in res:
        assert r.per_point_times
        assert r.xyz.shape[0] == 360  # one firing per direction
        assert np.abs(r.dt_ns).max() <= P // 2
        az = np.round(np.rad2deg(np.arctan2(r.xyz[:, 1], r.xyz[:, 0]))) % 360
        assert len(np.unique(az)) == 360


def test_clock_offset_moves_lidar_times() -> None:
    clouds = _sweeps(4)
    # Azimuth 90° is fired at k·P + 25 ms (LiDAR clock); with the camera 7 ms ahead, at +32 ms.
    r = next(sync_points(np.array([132_000_000 - 5]), clouds, clock_offset_ns=7_000_000))
    az = np.round(np.rad2deg(np.arctan2(r.xyz[:, 1], r.xyz[:, 0]))) % 360
    dt90 = r.dt_ns[az == 90]
    assert dt90.size == 1 and abs(int(dt90[0])) < P // 360 + 10


def test_fallback_to_nearest_stamp() -> None:
    clouds = _sweeps(3, with_times=False)
    stamps = [c.stamp_ns for c in clouds]
    r = next(sync_points(np.array([stamps[1] + 20_000_000]), clouds))
    assert not r.per_point_times
    assert np.all(r.dt_ns == -20_000_000)
    assert estimate_rotation_period_ns(clouds) == P


def test_deskew_recovers_static_world() -> None:
    # The LiDAR moves at 2 m/s along x. A static world point W is seen at W - v·t at time t.
    v = np.array([2.0, 0.0, 0.0])
    traj = Trajectory.constant_velocity(0, 400_000_000, v, np.zeros(3))
    W = np.array([[10.0, 0.0, 0.0]])
    t_fire = np.array([130_000_000])
    p = W - v * t_fire[0] * 1e-9
    cloud = PointCloud(p.astype(np.float32), None, None, np.zeros(1), int(t_fire[0]))
    t_frame = 180_000_000
    r = next(sync_points(np.array([t_frame]), [cloud], trajectory=traj))
    np.testing.assert_allclose(r.xyz[0], W[0] - v * t_frame * 1e-9, atol=1e-5)
    # Rotation: yaw at 1 rad/s; a point straight ahead 50 ms before the frame appears rotated.
    traj = Trajectory.constant_velocity(0, 400_000_000, np.zeros(3), np.array([0, 0, 1.0]))
    cloud = PointCloud(np.array([[5.0, 0, 0]], np.float32), None, None, np.zeros(1), 130_000_000)
    r = next(sync_points(np.array([t_frame]), [cloud], trajectory=traj))
    ang = np.arctan2(r.xyz[0, 1], r.xyz[0, 0])
    assert ang == pytest.approx(-0.05, abs=1e-6)


def test_stats_and_bad_input() -> None:
    s = sync_error_stats(np.array([-3, 1, 2]))
    assert s == {"median_ns": 1.0, "abs_median_ns": 2.0, "abs_max_ns": 3.0}
    with pytest.raises(ValueError, match="non-decreasing"):
        next(sync_points(np.array([5, 1]), _sweeps(1)))
    with pytest.raises(ValueError, match="increasing"):
        Trajectory(np.array([0, 0]), np.stack([np.eye(3)] * 2), np.zeros((2, 3)))


def test_read_trajectory(tmp_path) -> None:
    from tirdtrack.convert.sync import read_trajectory

    p = tmp_path / "odom.txt"
    s = np.sin(0.25)
    p.write_text(
        "# t_ns x y z qx qy qz qw\n"
        "0 0 0 0 0 0 0 1\n"
        f"1000000000, 2.0, 0, 0, 0, 0, {s:.12f}, {np.cos(0.25):.12f}\n"
    )
    traj = read_trajectory(p, clock_offset_ns=5)
    R, t = traj.pose_at(np.array([500_000_005]))
    np.testing.assert_allclose(t[0], [1.0, 0, 0])
    # Yaw 0.5 rad at the end (quaternion half-angle 0.25), halfway 0.25 rad.
    assert np.arctan2(R[0, 1, 0], R[0, 0, 0]) == pytest.approx(0.25)
    bad = tmp_path / "bad.txt"
    bad.write_text("0 0 0 0 0 0 0 2\n1 0 0 0 0 0 0 1\n")
    with pytest.raises(ValueError, match=r"bad\.txt:1: quaternion norm"):
        read_trajectory(bad)
    bad.write_text("5 0 0 0 0 0 0 1\n5 0 0 0 0 0 0 1\n")
    with pytest.raises(ValueError, match="strictly increasing"):
        read_trajectory(bad)

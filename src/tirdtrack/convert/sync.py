"""Time synchronisation of thermal frames with LiDAR points, and deskewing.

A spinning LiDAR fires each direction once per rotation, so the points *fired closest in time* to a
camera exposure at ``t`` are, direction by direction, exactly the points fired in the window
``[t − P/2, t + P/2)`` of one rotation period ``P`` centred on ``t``. That window usually spans
two sweeps; using it (instead of the nearest sweep by its header stamp, which is the time of the
last packet and can be off by up to a full period, reference §2) bounds every point's time error
by ``P/2`` and makes the error of the points that fall into the camera's view — the ones that
matter — as small as the rotation phase allows (a 50° view is swept in 14 ms at 10 Hz).

Clocks: LiDAR times are moved into the camera clock with the calibration's ``clock_offset_ns``
(``t_cam = t_lidar + clock_offset_ns``). Per frame we keep ``dt_ns = t_point − t_frame`` for each
selected point; after projection the statistics of the in-view points are the frame's sync error.

Deskew: when the rig moves, a point fired at ``t_p`` is re-expressed in the LiDAR frame at the
exposure time: ``p' = T_world_lidar(t_frame)⁻¹ · T_world_lidar(t_p) · p`` with poses interpolated
from a :class:`Trajectory` (linear translation, spherical-linear rotation).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tirdtrack.io.pointcloud import PointCloud

__all__ = [
    "SyncedPoints",
    "Trajectory",
    "estimate_rotation_period_ns",
    "read_trajectory",
    "sync_error_stats",
    "sync_points",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Trajectory:
    """Timed poses ``T_world_lidar``: ``t_ns`` ``(K,)`` int64 increasing (camera clock),
    ``R`` ``(K, 3, 3)``, ``t`` ``(K, 3)`` metres. Interpolated linearly / by slerp; clamped at the
    ends (outside the samples the rig is assumed to stand still)."""

    t_ns: np.ndarray
    R: np.ndarray
    t: np.ndarray

    def __post_init__(self) -> None:
        t_ns = np.asarray(self.t_ns, dtype=np.int64)
        if t_ns.ndim != 1 or t_ns.size < 2 or np.any(np.diff(t_ns) <= 0):
            raise ValueError("trajectory: need >= 2 strictly increasing timestamps")
        R = np.asarray(self.R, dtype=np.float64)
        t = np.asarray(self.t, dtype=np.float64)
        if R.shape != (t_ns.size, 3, 3) or t.shape != (t_ns.size, 3):
            raise ValueError(
                f"trajectory: R {R.shape} / t {t.shape} do not match {t_ns.size} stamps"
            )
        object.__setattr__(self, "t_ns", t_ns)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)

    @classmethod
    def constant_velocity(
        cls, t0_ns: int, t1_ns: int, v_mps: np.ndarray, omega_radps: np.ndarray, n: int = 32
    ) -> Trajectory:
        """Uniform motion from the identity at ``t0_ns``: linear velocity ``v_mps`` and angular
        velocity ``omega_radps`` (both ``(3,)``, world frame)."""
        from scipy.spatial.transform import Rotation  # lazy: scipy costs ~0.6 s CPU to import

        ts = np.linspace(t0_ns, t1_ns, n).astype(np.int64)
        dt = (ts - t0_ns) * 1e-9
        R = Rotation.from_rotvec(dt[:, None] * np.asarray(omega_radps, float)[None]).as_matrix()
        return cls(ts, R, dt[:, None] * np.asarray(v_mps, float)[None])

    def pose_at(self, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated ``R`` ``(N, 3, 3)`` and ``t`` ``(N, 3)`` at times ``t_ns`` ``(N,)``."""
        from scipy.spatial.transform import Rotation, Slerp

        q = np.clip(np.asarray(t_ns, dtype=np.int64), self.t_ns[0], self.t_ns[-1])
        qf = (q - self.t_ns[0]).astype(np.float64)
        kf = (self.t_ns - self.t_ns[0]).astype(np.float64)
        rot = Slerp(kf, Rotation.from_matrix(self.R))(qf).as_matrix()
        trans = np.stack([np.interp(qf, kf, self.t[:, k]) for k in range(3)], axis=1)
        return rot, trans


@dataclass(frozen=True)
class SyncedPoints:
    """LiDAR points paired with one camera frame.

    ``xyz``: ``(N, 3)`` float32 LiDAR frame (deskewed to ``t_frame_ns`` when a trajectory was
    given). ``dt_ns``: ``(N,)`` int64 firing time minus frame time (camera clock).
    ``per_point_times``: False when the clouds had no per-point times (then ``dt_ns`` is the sweep
    stamp's offset for every point).
    """

    frame_index: int
    t_frame_ns: int
    xyz: np.ndarray
    dt_ns: np.ndarray
    per_point_times: bool


def read_trajectory(path: str | Path, clock_offset_ns: int = 0) -> Trajectory:
    """Poses ``T_world_lidar`` from a text file, one per line: ``t_ns x y z qx qy qz qw``.

    The TUM trajectory layout with integer nanosecond stamps (LiDAR clock unless the odometry is
    stamped by the camera: ``clock_offset_ns`` is added, as for LiDAR times); ``#`` starts a
    comment; commas or whitespace separate values. The pose is the LiDAR's (apply the extrinsics
    of another odometry frame before writing the file).

    Raises:
        ValueError: a line without 8 numbers, a non-unit quaternion, unordered stamps (the message
            names the file and line).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"trajectory file not found: {path}")
    t, pos, quat = [], [], []
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        text = line.split("#", 1)[0].replace(",", " ").split()
        if not text:
            continue
        if len(text) != 8:
            raise ValueError(f"{path}:{lineno}: expected 8 values t_ns x y z qx qy qz qw")
        try:
            t.append(int(text[0]))
            vals = [float(v) for v in text[1:]]
        except ValueError:
            raise ValueError(f"{path}:{lineno}: non-numeric value") from None
        q = np.array(vals[3:])
        if not abs(float(np.linalg.norm(q)) - 1.0) < 1e-3:
            raise ValueError(f"{path}:{lineno}: quaternion norm {np.linalg.norm(q):.4f}, not 1")
        pos.append(vals[:3])
        quat.append(q)
    if len(t) < 2:
        raise ValueError(f"{path}: need at least 2 poses, found {len(t)}")
    ts = np.asarray(t, dtype=np.int64) + int(clock_offset_ns)
    if np.any(np.diff(ts) <= 0):
        k = int(np.flatnonzero(np.diff(ts) <= 0)[0])
        raise ValueError(f"{path}: stamps not strictly increasing at pose {k + 1}")
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(np.asarray(quat)).as_matrix()
    return Trajectory(ts, R, np.asarray(pos, dtype=np.float64))


def estimate_rotation_period_ns(clouds: list[PointCloud]) -> int:
    """Median spacing of consecutive sweep stamps (ns); 100 ms (10 Hz) if it cannot be measured."""
    stamps = np.array([c.stamp_ns for c in clouds if c.stamp_ns is not None], dtype=np.int64)
    if stamps.size >= 2:
        d = np.diff(np.sort(stamps))
        d = d[d > 0]
        if d.size:
            return int(np.median(d))
    return 100_000_000


def _times_ns(cloud: PointCloud, offset_ns: int) -> tuple[np.ndarray, bool]:
    pt = cloud.point_times_ns()
    if pt is not None:
        return pt + offset_ns, True
    if cloud.stamp_ns is None:
        raise ValueError("sync: a point cloud has neither per-point times nor a stamp")
    return np.full(len(cloud), cloud.stamp_ns + offset_ns, dtype=np.int64), False


def sync_points(
    frame_t_ns: np.ndarray,
    clouds: Iterable[PointCloud],
    *,
    clock_offset_ns: int = 0,
    rotation_period_ns: int = 100_000_000,
    trajectory: Trajectory | None = None,
) -> Iterator[SyncedPoints]:
    """Pair each camera frame with the LiDAR points fired closest to it (module docstring).

    Args:
        frame_t_ns: ``(N,)`` int64 exposure times, camera clock, non-decreasing.
        clouds: sweeps in time order (a generator is fine: only ~2 sweeps are held at once).
        clock_offset_ns: camera clock − LiDAR clock.
        rotation_period_ns: LiDAR rotation period (:func:`estimate_rotation_period_ns`).
        trajectory: ``T_world_lidar`` poses for deskewing (camera clock), or None (static rig).

    Yields:
        One :class:`SyncedPoints` per frame, in frame order. Clouds without per-point times fall
        back to whole sweeps: the sweep whose stamp is nearest to the frame.
    """
    ft = np.asarray(frame_t_ns, dtype=np.int64)
    if ft.ndim != 1 or np.any(np.diff(ft) < 0):
        raise ValueError("sync: frame times must be a non-decreasing (N,) array")
    half = rotation_period_ns // 2
    it = iter(clouds)
    buf: deque[tuple[np.ndarray, np.ndarray, bool]] = deque()
    exhausted = False

    def pull() -> bool:
        nonlocal exhausted
        if exhausted:
            return False
        try:
            c = next(it)
        except StopIteration:
            exhausted = True
            return False
        t, per_point = _times_ns(c, clock_offset_ns)
        buf.append((c.xyz, t, per_point))
        return True

    for i, t_f in enumerate(ft):
        # Load sweeps until one starts after the window (or the data end).
        while (not buf or buf[-1][1].min() < t_f + half) and pull():
            pass
        # Drop sweeps that ended before the window (they cannot hold a closer firing).
        while len(buf) > 1 and buf[0][1].max() < t_f - half and buf[1][1].min() <= t_f + half:
            buf.popleft()
        if not buf:
            raise ValueError("sync: no LiDAR data")
        per_point = all(b[2] for b in buf)
        if per_point:
            xyz = np.concatenate([b[0] for b in buf])
            t = np.concatenate([b[1] for b in buf])
            sel = (t >= t_f - half) & (t < t_f + half)
            xyz, t = xyz[sel], t[sel]
        else:
            k = int(np.argmin([abs(int(b[1][0]) - int(t_f)) for b in buf]))
            xyz, t = buf[k][0], buf[k][1]
        dt = t - t_f
        if trajectory is not None and xyz.shape[0]:
            xyz = _deskew(xyz, t, int(t_f), trajectory)
        yield SyncedPoints(i, int(t_f), np.asarray(xyz, np.float32), dt, per_point)


def _deskew(xyz: np.ndarray, t_ns: np.ndarray, t_ref_ns: int, traj: Trajectory) -> np.ndarray:
    """``p' = T(t_ref)⁻¹ T(t_p) p``; points are grouped by time (µs bins) to bound the slerps."""
    tb = (t_ns // 1000) * 1000
    uniq, inv = np.unique(tb, return_inverse=True)
    R_p, t_p = traj.pose_at(uniq)
    R_r, t_r = traj.pose_at(np.array([t_ref_ns]))
    Rrt = R_r[0].T
    world = np.einsum("nij,nj->ni", R_p[inv], xyz.astype(np.float64)) + t_p[inv]
    return ((world - t_r[0]) @ Rrt.T).astype(np.float32)


def sync_error_stats(dt_ns: np.ndarray) -> dict[str, float]:
    """Summary of in-view point time offsets (ns): signed median, median and max of ``|dt|``."""
    dt = np.asarray(dt_ns, dtype=np.float64)
    if dt.size == 0:
        return {
            "median_ns": float("nan"),
            "abs_median_ns": float("nan"),
            "abs_max_ns": float("nan"),
        }
    a = np.abs(dt)
    return {
        "median_ns": float(np.median(dt)),
        "abs_median_ns": float(np.median(a)),
        "abs_max_ns": float(a.max()),
    }

"""Analytic check scenes for projection and completion: a room, a floor and cylinder "people".

Not the simulator (``tirdtrack.sim`` renders thermal images, motion and sensors); this is the
smallest scene with *exact* dense depth, so projection, completion and localisation can be checked
against closed-form truth in tests and benchmarks. Every ray–surface intersection is vectorised.

Frames: LiDAR x forward, y left, z up, at ``lidar_height_m`` above the floor; the camera looks
along LiDAR x (``R_CAM_LIDAR``), offset by ``T_cam_lidar.t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.lidar import VLP16
from tirdtrack.core.transforms import RigidTransform

__all__ = [
    "R_CAM_LIDAR",
    "VLP16_ELEVATIONS_DEG",
    "Cylinder",
    "RoomScene",
    "vlp16_directions",
]

#: LiDAR (x fwd, y left, z up) → camera (x right, y down, z fwd).
R_CAM_LIDAR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
#: VLP-16 beam elevations ordered by ring (ring 0 = −15°): the one spec, ``core.lidar.VLP16``.
VLP16_ELEVATIONS_DEG = np.asarray(VLP16.ring_elevations_deg, dtype=np.float64)


def vlp16_directions(
    az_step_deg: float = 0.2, az_range_deg: tuple[float, float] = (-180.0, 180.0)
) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions of one VLP-16 sweep, ``(N, 3)`` float64, and their ring ``(N,)``.

    ``az_step_deg`` 0.2° is 600 rpm (10 Hz). Azimuth 0 = LiDAR +x, positive towards +y (left).
    """
    az = np.deg2rad(np.arange(az_range_deg[0], az_range_deg[1], az_step_deg))
    el = np.deg2rad(VLP16_ELEVATIONS_DEG)
    A, E = np.meshgrid(az, el)
    dirs = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1)
    ring = np.broadcast_to(np.arange(VLP16.n_lasers)[:, None], A.shape)
    return dirs.reshape(-1, 3), ring.reshape(-1).astype(np.int16)


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder standing on the floor: centre ``(x, y)`` in the LiDAR frame, metres."""

    x: float
    y: float
    radius: float = 0.22
    height: float = 1.75


@dataclass(frozen=True)
class RoomScene:
    """Box room (floor, ceiling, four walls) seen from the LiDAR origin, plus cylinders."""

    lidar_height_m: float = 0.8
    ceiling_m: float = 2.8
    front_m: float = 12.0
    back_m: float = 4.0
    left_m: float = 4.0
    right_m: float = 4.0
    people: tuple[Cylinder, ...] = field(default_factory=tuple)

    def raycast(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Distance along each ray to the first hit, ``(N,)`` float64 (``inf`` if none).

        ``origins``: ``(3,)`` or ``(N, 3)``, ``dirs``: ``(N, 3)`` unit vectors, LiDAR frame.
        """
        o = np.broadcast_to(np.asarray(origins, dtype=np.float64), dirs.shape)
        best = np.full(dirs.shape[0], np.inf)
        planes = [
            (2, -self.lidar_height_m),
            (2, self.ceiling_m - self.lidar_height_m),
            (0, self.front_m),
            (0, -self.back_m),
            (1, self.left_m),
            (1, -self.right_m),
        ]
        with np.errstate(divide="ignore", invalid="ignore"):
            for axis, c in planes:
                t = (c - o[:, axis]) / dirs[:, axis]
                best = np.where((t > 1e-6) & (t < best), t, best)
            for p in self.people:
                ox, oy = o[:, 0] - p.x, o[:, 1] - p.y
                a = dirs[:, 0] ** 2 + dirs[:, 1] ** 2
                b = 2 * (ox * dirs[:, 0] + oy * dirs[:, 1])
                cc = ox**2 + oy**2 - p.radius**2
                disc = b * b - 4 * a * cc
                t = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
                zc = o[:, 2] + t * dirs[:, 2] + self.lidar_height_m
                hit = (disc >= 0) & (t > 1e-6) & (zc >= 0) & (zc <= p.height)
                best = np.where(hit & (t < best), t, best)
        return best

    def lidar_points(self, az_step_deg: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
        """One noise-free VLP-16 sweep: points ``(N, 3)`` LiDAR frame, ring ``(N,)``."""
        dirs, ring = vlp16_directions(az_step_deg)
        t = self.raycast(np.zeros(3), dirs)
        ok = np.isfinite(t) & (t <= VLP16.max_range_m)
        return dirs[ok] * t[ok, None], ring[ok]

    def dense_depth(self, camera: PinholeCamera, T_cam_lidar: RigidTransform) -> np.ndarray:
        """True camera-frame z for every pixel centre, ``(H, W)`` float32 metres."""
        rays_cam = camera.ray_directions().reshape(-1, 3)  # z = 1
        T_lidar_cam = T_cam_lidar.inverse()
        dirs = rays_cam @ T_lidar_cam.R.T
        norm = np.linalg.norm(dirs, axis=1)
        t = self.raycast(T_lidar_cam.t, dirs / norm[:, None])
        # Distance along a unit ray / |ray with z_cam = 1| = camera z.
        return (t / norm).reshape(camera.height, camera.width).astype(np.float32)

    def person_box(self, person: Cylinder, camera: PinholeCamera, T_cam_lidar: RigidTransform):
        """Tight ``x, y, w, h`` box of a cylinder's silhouette (8 rim points × 2 heights)."""
        ang = np.linspace(0, 2 * np.pi, 33)[:-1]
        rim = np.stack(
            [person.x + person.radius * np.cos(ang), person.y + person.radius * np.sin(ang)], 1
        )
        z = np.array([-self.lidar_height_m, person.height - self.lidar_height_m])
        pts = np.concatenate([np.column_stack([rim, np.full(len(rim), zz)]) for zz in z])
        uv, _ = camera.project(T_cam_lidar.apply(pts))
        x0, y0 = uv.min(axis=0) + 0.5
        x1, y1 = uv.max(axis=0) + 0.5
        return np.array([x0, y0, x1 - x0, y1 - y0])

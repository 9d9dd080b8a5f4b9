"""Pinhole camera with OpenCV-style distortion (k1, k2, p1, p2, k3).

Camera frame: x right, y down, z forward (OpenCV). Projections use OpenCV's pixel convention, in
which the centre of pixel column ``i`` sits at coordinate ``u = i``, so that intrinsics from any
calibration tool (OpenCV, Kalibr, ROS ``camera_info``) apply unchanged. Boxes use the continuous
convention of design.md (pixel ``i`` covers ``[i, i+1)``), hence ``box_x = u + 0.5`` for the same
point; :meth:`PinholeCamera.pixel_index` does the rounding from a projection to a pixel.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["MAX_IMAGE_PIXELS", "MAX_IMAGE_SIDE", "PinholeCamera", "image_size_fault"]

#: largest image side and pixel count accepted anywhere (a 16-bit 8192x8192 frame is 128 MiB);
#: checked before allocation (docs/dataset-format.md, "Limits").
MAX_IMAGE_SIDE = 16384
MAX_IMAGE_PIXELS = 1 << 26


def image_size_fault(width: object, height: object) -> str | None:
    """Why ``width x height`` is no valid image size, or ``None``: both integers (not bool,
    not strings, not fractional), sides ``1..MAX_IMAGE_SIDE``, at most ``MAX_IMAGE_PIXELS``."""
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            return f"image {name} must be an integer, got {v!r}"
    w, h = int(width), int(height)  # type: ignore[call-overload]
    if not (1 <= w <= MAX_IMAGE_SIDE and 1 <= h <= MAX_IMAGE_SIDE) or w * h > MAX_IMAGE_PIXELS:
        return (
            f"image size {w}x{h} outside the limits (sides 1..{MAX_IMAGE_SIDE}, at most "
            f"{MAX_IMAGE_PIXELS} pixels)"
        )
    return None


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, distortion and image size.

    ``dist`` holds OpenCV's ``(k1, k2, p1, p2, k3)``; shorter tuples are zero-padded.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    dist: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        d = tuple(float(v) for v in self.dist)
        if len(d) > 5:
            raise ValueError(
                f"camera: at most 5 distortion coefficients (k1,k2,p1,p2,k3), got {len(d)}"
            )
        d = d + (0.0,) * (5 - len(d))
        object.__setattr__(self, "dist", d)
        for name in ("fx", "fy", "cx", "cy"):
            v = float(getattr(self, name))
            if not np.isfinite(v):
                raise ValueError(f"camera: {name} = {v} is not finite")
            object.__setattr__(self, name, v)
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(
                f"camera: focal lengths must be positive, got fx={self.fx}, fy={self.fy}"
            )
        fault = image_size_fault(self.width, self.height)
        if fault is not None:
            raise ValueError(f"camera: {fault}")
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))
        if not (0 <= self.cx <= self.width and 0 <= self.cy <= self.height):
            raise ValueError(
                f"camera: principal point ({self.cx}, {self.cy}) lies outside the "
                f"{self.width}x{self.height} image"
            )
        if not all(np.isfinite(d)):
            raise ValueError(f"camera: distortion {d} has non-finite entries")

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_fov(
        cls, width: int, height: int, hfov_deg: float, dist: tuple[float, ...] = ()
    ) -> PinholeCamera:
        """Square pixels, principal point at the image centre, given horizontal field of view."""
        fx = 0.5 * width / np.tan(np.deg2rad(hfov_deg) / 2)
        return cls(
            fx, fx, (width - 1) / 2, (height - 1) / 2, width, height, tuple(dist) or (0.0,) * 5
        )

    @classmethod
    def from_K(cls, K: Any, width: int, height: int, dist: Any = ()) -> PinholeCamera:  # noqa: N802
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise ValueError(f"camera: K must be 3x3, got shape {K.shape}")
        return cls(K[0, 0], K[1, 1], K[0, 2], K[1, 2], width, height, tuple(np.ravel(dist)))

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (the intrinsic matrix is K everywhere)
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=np.float64)

    @property
    def has_distortion(self) -> bool:
        return any(v != 0.0 for v in self.dist)

    def to_dict(self) -> dict[str, Any]:
        return {
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "width": self.width,
            "height": self.height,
            "dist": list(self.dist),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PinholeCamera:
        return cls(
            d["fx"], d["fy"], d["cx"], d["cy"], d["width"], d["height"], tuple(d.get("dist", ()))
        )

    # -- distortion on normalised coordinates --------------------------------------------------
    def distort_normalized(self, xn: np.ndarray, yn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply OpenCV's radial-tangential model to normalised image coordinates."""
        k1, k2, p1, p2, k3 = self.dist
        r2 = xn * xn + yn * yn
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = xn * radial + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn * xn)
        yd = yn * radial + p1 * (r2 + 2 * yn * yn) + 2 * p2 * xn * yn
        return xd, yd

    def undistort_normalized(
        self, xd: np.ndarray, yd: np.ndarray, iterations: int = 20
    ) -> tuple[np.ndarray, np.ndarray]:
        """Invert :meth:`distort_normalized` by fixed-point iteration (as cv2.undistortPoints)."""
        if not self.has_distortion:
            return xd, yd
        k1, k2, p1, p2, k3 = self.dist
        x, y = xd.copy(), yd.copy()
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x = (xd - dx) / radial
            y = (yd - dy) / radial
        return x, y

    # -- projection ------------------------------------------------------------------------------
    def project(self, points_cam: Any, min_z: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """Project ``(N, 3)`` camera-frame points.

        Returns ``uv`` ``(N, 2)`` float64 (OpenCV pixel coordinates) and ``valid`` ``(N,)`` bool:
        in front of the camera (``z > min_z``) and inside the image. Points behind the camera get
        ``nan`` coordinates.
        """
        p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        front = z > min_z
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = np.where(front, p[:, 0] / z, np.nan)
            yn = np.where(front, p[:, 1] / z, np.nan)
        if self.has_distortion:
            xn, yn = self.distort_normalized(xn, yn)
        u = self.fx * xn + self.cx
        v = self.fy * yn + self.cy
        uv = np.stack([u, v], axis=1)
        with np.errstate(invalid="ignore"):
            inside = (u >= -0.5) & (u < self.width - 0.5) & (v >= -0.5) & (v < self.height - 0.5)
        return uv, front & inside

    def pixel_index(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer ``(col, row)`` of the pixel containing each projected point (OpenCV centres)."""
        return np.floor(uv[:, 0] + 0.5).astype(np.int64), np.floor(uv[:, 1] + 0.5).astype(np.int64)

    def undistort_points(self, uv: Any) -> np.ndarray:
        """Distorted pixel coordinates ``(N, 2)`` → ideal (undistorted) pixel coordinates."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        xd = (uv[:, 0] - self.cx) / self.fx
        yd = (uv[:, 1] - self.cy) / self.fy
        x, y = self.undistort_normalized(xd, yd)
        return np.stack([self.fx * x + self.cx, self.fy * y + self.cy], axis=1)

    def unproject(self, uv: Any, depth_m: Any) -> np.ndarray:
        """Pixel coordinates ``(N, 2)`` and depths ``(N,)`` (metres, along z) → ``(N, 3)``."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        z = np.asarray(depth_m, dtype=np.float64).reshape(-1)
        if z.shape[0] != uv.shape[0]:
            raise ValueError(f"unproject: {uv.shape[0]} pixels but {z.shape[0]} depths")
        x, y = self.undistort_normalized(
            (uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy
        )
        return np.stack([x * z, y * z, z], axis=1)

    def ray_directions(self) -> np.ndarray:
        """Unit-z ray for every pixel centre, ``(H, W, 3)`` float64 (``z = 1``), undistorted."""
        u, v = np.meshgrid(
            np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64)
        )
        x, y = self.undistort_normalized((u - self.cx) / self.fx, (v - self.cy) / self.fy)
        return np.stack([x, y, np.ones_like(x)], axis=-1)

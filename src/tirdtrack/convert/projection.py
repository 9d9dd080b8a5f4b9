"""LiDAR points → metric depth image in a (distorted) camera.

The depth stored per pixel is the point's **z in the camera frame** (metres along the optical
axis), not its Euclidean range: that is what depth cameras, KITTI's depth maps and
``PinholeCamera.unproject`` use. Pixels without a point hold 0 ("no return").

Pipeline (reference lidar-and-sensors.md §2): ``p_cam = T_cam_lidar · p_lidar`` → range limits
(on the LiDAR's own range, as the sensor's blind zone and maximum range are defined there) → keep
``z > 0`` → OpenCV radial-tangential distortion → round to the pixel whose centre is nearest →
z-buffer (nearest point wins) → optionally the parallax filter.

Parallax filter: the LiDAR sits beside the camera, so it sees background behind the edge of a
foreground object that the camera cannot see; those background points "bleed" into the foreground
silhouette. Moving the viewpoint from the LiDAR centre ``c`` (camera frame) to the camera shifts a
point at depth ``Z`` by ``s/Z`` pixels with ``s = (fx·c_x, fy·c_y)``: nearer surfaces slide farther,
over background points, along ``+s``. A point at depth ``d`` is dropped when a point nearer by more
than ``max(gap_m, gap_rel·d_near)`` lies on the one-sided segment from it along ``+s`` (±1 px
across) no longer than the pair's shift ``|s|·(1/d_near − 1/d)`` (reference §2: person at 5 m,
wall at 15 m, fx = 274.5, 10 cm baseline → 3.7 px). It is one-sided because background just
*outside* the far edge of an object is really visible to both sensors. The segment minimum comes
from one ``cv2.erode`` per window radius, so the filter is a few image passes, no per-point loop.
With a zero baseline it removes nothing.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.lidar import VLP16
from tirdtrack.core.transforms import RigidTransform

__all__ = [
    "ProjectedPoints",
    "depth_to_points",
    "parallax_occluded",
    "points_to_depth",
    "project_points",
    "visible_points",
]

log = logging.getLogger(__name__)

#: Window radii (pixels) the parallax filter searches. Shifts beyond 16 px are rare: fx·b·(1/Z_fg −
#: 1/Z_bg) with fx≈275 and b=0.1 m reaches 13.8 px only for a surface at 2 m against infinity.
PARALLAX_RADII_PX = (1, 2, 3, 4, 6, 8, 11, 16)


@dataclass(frozen=True)
class ProjectedPoints:
    """The points that survived projection, one per occupied pixel after the z-buffer.

    ``rows``, ``cols``: ``(M,)`` int64 pixel indices; ``depth_m``: ``(M,)`` float32 camera-frame
    z in metres; ``index``: ``(M,)`` int64 row of each point in the input array (to carry per-point
    attributes such as firing time or intensity into the image).
    """

    rows: np.ndarray
    cols: np.ndarray
    depth_m: np.ndarray
    index: np.ndarray

    def __len__(self) -> int:
        return int(self.rows.shape[0])

    def to_image(self, height: int, width: int, values: np.ndarray | None = None) -> np.ndarray:
        """Scatter ``values`` (default: depth) into a ``(height, width)`` float32 image, else 0."""
        out = np.zeros((height, width), dtype=np.float32)
        out[self.rows, self.cols] = self.depth_m if values is None else values
        return out


def _as_points(points_lidar: np.ndarray) -> np.ndarray:
    p = np.asarray(points_lidar)
    if p.ndim != 2 or p.shape[1] < 3:
        raise ValueError(f"points_lidar: expected an (N, 3+) array, got shape {p.shape}")
    # float32 is exact to < 0.01 mm at 100 m and halves the memory traffic of a sweep.
    return np.ascontiguousarray(p[:, :3], dtype=np.float32)


def _check_finite(xyz: np.ndarray) -> None:
    bad = ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"points_lidar: {int(bad.sum())} of {len(xyz)} points have NaN/inf coordinates "
            f"(first at row {first}); drop no-return points before projecting"
        )


_BOUNDS_CACHE: dict[int, tuple[PinholeCamera, tuple[float, float, float, float]]] = {}


def _normalised_bounds(camera: PinholeCamera) -> tuple[float, float, float, float]:
    # Keyed by identity (hashing the dataclass costs more than the lookup saves); the stored
    # camera keeps the id from being reused while the entry lives.
    hit = _BOUNDS_CACHE.get(id(camera))
    if hit is not None and hit[0] is camera:
        return hit[1]
    if len(_BOUNDS_CACHE) > 64:
        _BOUNDS_CACHE.clear()
    b = _compute_bounds(camera)
    _BOUNDS_CACHE[id(camera)] = (camera, b)
    return b


def _compute_bounds(camera: PinholeCamera) -> tuple[float, float, float, float]:
    """Undistorted normalised-coordinate box that maps into the image (plus a 10 % margin).

    Points outside it cannot land in the image, so they are culled before the per-point work. The
    polynomial distortion model is only valid near the image: far off-axis points can fold back
    into the frame (a known trap of ``cv2.projectPoints``), so points outside this box are dropped
    before distortion is applied.
    """
    w, h = camera.width, camera.height
    edge = np.concatenate(
        [
            np.stack([np.linspace(-0.5, w - 0.5, 64), np.full(64, -0.5)], 1),
            np.stack([np.linspace(-0.5, w - 0.5, 64), np.full(64, h - 0.5)], 1),
            np.stack([np.full(64, -0.5), np.linspace(-0.5, h - 0.5, 64)], 1),
            np.stack([np.full(64, w - 0.5), np.linspace(-0.5, h - 0.5, 64)], 1),
        ]
    )
    und = camera.undistort_points(edge)
    xn = (und[:, 0] - camera.cx) / camera.fx
    yn = (und[:, 1] - camera.cy) / camera.fy
    mx = 0.1 * (xn.max() - xn.min())
    my = 0.1 * (yn.max() - yn.min())
    return xn.min() - mx, xn.max() + mx, yn.min() - my, yn.max() + my


def project_points(
    points_lidar: np.ndarray,
    camera: PinholeCamera,
    T_cam_lidar: RigidTransform,
    *,
    min_range_m: float = VLP16.min_range_m,
    max_range_m: float = VLP16.max_range_m,
) -> ProjectedPoints:
    """Project LiDAR points and z-buffer them (nearest point per pixel wins).

    Args:
        points_lidar: ``(N, 3+)`` float, metres, LiDAR frame; extra columns are ignored.
        camera: intrinsics, distortion and image size.
        T_cam_lidar: maps LiDAR-frame points into the camera frame.
        min_range_m, max_range_m: keep points whose Euclidean range *from the LiDAR* lies in
            ``[min_range_m, max_range_m]``.

    Returns:
        :class:`ProjectedPoints`, one entry per occupied pixel.

    Raises:
        ValueError: wrong shape or non-finite coordinates.
    """
    xyz = _as_points(points_lidar)
    R = T_cam_lidar.R.astype(np.float32)
    t = T_cam_lidar.t.astype(np.float32)
    # Cull cheaply first: camera z needs one dot product per point, and a full sweep has ~7x more
    # points than a 50° camera sees.
    z_all = xyz @ R[2] + t[2]
    # Any NaN/inf coordinate makes its z non-finite (NaN·0 and inf·0 are NaN), so one sum over
    # z checks the whole cloud; the detailed check runs only then (a finite overflow passes it).
    if not np.isfinite(z_all.sum(dtype=np.float64)):
        _check_finite(xyz)
    keep = np.flatnonzero(z_all > 1e-3)
    z = z_all[keep]
    # np.take is several times faster than fancy indexing for selecting (N, 3) rows.
    q = np.take(xyz, keep, axis=0)
    xn = (q @ R[0] + t[0]) / z
    yn = (q @ R[1] + t[1]) / z
    x0, x1, y0, y1 = _normalised_bounds(camera)
    r2 = np.einsum("ij,ij->i", q, q)
    ok = np.flatnonzero(
        (xn >= x0)
        & (xn <= x1)
        & (yn >= y0)
        & (yn <= y1)
        & (r2 >= min_range_m**2)
        & (r2 <= max_range_m**2)
    )
    keep, z, xn, yn = keep[ok], z[ok], xn[ok], yn[ok]
    if any(camera.dist):
        xn, yn = camera.distort_normalized(xn, yn)
    # OpenCV convention: pixel i's centre is at u = i, so the containing pixel is floor(u + 0.5).
    col = np.floor(camera.fx * xn + camera.cx + 0.5).astype(np.int64)
    row = np.floor(camera.fy * yn + camera.cy + 0.5).astype(np.int64)
    inside = (col >= 0) & (col < camera.width) & (row >= 0) & (row < camera.height)
    keep, z, col, row = keep[inside], z[inside], col[inside], row[inside]
    # z-buffer: sort by (pixel, depth); the first entry of each pixel run is the nearest point.
    # One float64 key (pixel index + depth scaled into [0, 0.5)) sorts ~5x faster than lexsort;
    # pixel indices < 2^26 leave > 2^-26 relative depth resolution, far below the LiDAR's 2 mm.
    flat = row * camera.width + col
    if z.shape[0] == 0:
        order = np.zeros(0, dtype=np.int64)
    else:
        order = np.argsort(flat + z / (2.0 * float(z.max()) + 1.0))
    flat_s = flat[order]
    first = np.ones(flat_s.shape[0], dtype=bool)
    first[1:] = flat_s[1:] != flat_s[:-1]
    sel = order[first]
    return ProjectedPoints(
        rows=row[sel], cols=col[sel], depth_m=z[sel].astype(np.float32), index=keep[sel]
    )


def _ray_kernel(direction: np.ndarray, radius: int) -> np.ndarray:
    """``(2r+1)²`` uint8 kernel: offsets ``round(λ·r·direction)`` for λ in [0, 1], ±1 px across it.

    Used with ``cv2.erode`` (anchor at the centre), it takes the minimum over a one-sided segment
    that starts at the pixel itself and runs ``radius`` pixels along ``direction``.
    """
    k = np.zeros((2 * radius + 1, 2 * radius + 1), dtype=np.uint8)
    lam = np.linspace(0.0, 1.0, 4 * radius + 1)
    perp = np.array([-direction[1], direction[0]])
    for off in (-1.0, 0.0, 1.0):
        x = np.rint(radius + lam * radius * direction[0] + off * perp[0]).astype(int)
        y = np.rint(radius + lam * radius * direction[1] + off * perp[1]).astype(int)
        ok = (x >= 0) & (x <= 2 * radius) & (y >= 0) & (y <= 2 * radius)
        k[y[ok], x[ok]] = 1
    return k


def _erode_inf(img: np.ndarray, kernel: np.ndarray, anchor: tuple[int, int]) -> np.ndarray:
    return cv2.erode(img, kernel, anchor=anchor, borderType=cv2.BORDER_CONSTANT, borderValue=np.inf)


class _SegmentMin:
    """Minimum of an image over the one-sided segment of :func:`_ray_kernel`, per radius.

    A baseline within ~6° of an image axis (the usual side-by-side or stacked mounting) is a
    3-wide rectangle: its 3-wide cross-direction minimum is taken once, and each radius costs one
    1-D erosion along the axis — several times cheaper than the general 2-D kernel.
    """

    def __init__(self, img: np.ndarray, direction: np.ndarray) -> None:
        self.img = img
        self.direction = direction
        dx, dy = float(direction[0]), float(direction[1])
        self.axis = "x" if abs(dy) < 0.1 else "y" if abs(dx) < 0.1 else None
        self.positive = (dx > 0) if self.axis == "x" else (dy > 0)
        if self.axis == "x":
            self.base = _erode_inf(img, np.ones((3, 1), np.uint8), (0, 1))
        elif self.axis == "y":
            self.base = _erode_inf(img, np.ones((1, 3), np.uint8), (1, 0))

    def __call__(self, radius: int) -> np.ndarray:
        if self.axis == "x":
            k = np.ones((1, radius + 1), np.uint8)
            return _erode_inf(self.base, k, (0 if self.positive else radius, 0))
        if self.axis == "y":
            k = np.ones((radius + 1, 1), np.uint8)
            return _erode_inf(self.base, k, (0, 0 if self.positive else radius))
        return _erode_inf(self.img, _ray_kernel(self.direction, radius), (radius, radius))


def parallax_occluded(
    proj: ProjectedPoints,
    camera: PinholeCamera,
    lidar_origin_cam: np.ndarray,
    *,
    gap_m: float = 0.3,
    gap_rel: float = 0.1,
    radii_px: tuple[int, ...] = PARALLAX_RADII_PX,
) -> np.ndarray:
    """Boolean ``(M,)`` mask of projected points hidden from the camera by nearer points.

    Moving the viewpoint from the LiDAR to the camera shifts a point at depth ``Z`` by
    ``s / Z`` pixels, ``s = (fx·c_x, fy·c_y)``, with ``c`` the LiDAR origin in the camera frame, so
    a nearer surface slides over farther points along ``+s``. A point at depth ``d`` is hidden when
    a point nearer by more than ``max(gap_m, gap_rel·d_near)`` lies on the segment from it towards
    ``+s`` within the parallax shift of that pair, ``|s|·(1/d_near − 1/d)`` pixels. Windows of the
    listed radii are checked with one erosion each; a pair at distance between two radii is tested
    against the larger one (conservative: it keeps the point).

    Args:
        proj: z-buffered points of :func:`project_points`.
        camera: the camera they were projected into.
        lidar_origin_cam: ``(3,)`` LiDAR centre in the camera frame, metres (``T_cam_lidar.t``).
    """
    n = len(proj)
    occluded = np.zeros(n, dtype=bool)
    s = np.array([camera.fx * lidar_origin_cam[0], camera.fy * lidar_origin_cam[1]], dtype=float)
    s_norm = float(np.hypot(*s))
    if n == 0 or s_norm == 0.0:
        return occluded
    direction = s / s_norm
    d = proj.depth_m.astype(np.float32)
    img = np.full((camera.height, camera.width), np.inf, dtype=np.float32)
    img[proj.rows, proj.cols] = d
    # No pair can shift farther than the nearest point against the farthest.
    r_max = s_norm * (1.0 / float(d.min()) - 1.0 / float(d.max()))
    seg_min = _SegmentMin(img, direction)
    flat = proj.rows * camera.width + proj.cols
    for r in radii_px:
        if r > r_max + 1:
            break
        near = seg_min(r).reshape(-1).take(flat)
        with np.errstate(divide="ignore", invalid="ignore"):
            gap_ok = d - near > np.maximum(gap_m, gap_rel * near)
            shift = s_norm * (1.0 / near - 1.0 / d)
        occluded |= gap_ok & (shift >= r)
    return occluded


def visible_points(
    points_lidar: np.ndarray,
    camera: PinholeCamera,
    T_cam_lidar: RigidTransform,
    *,
    min_range_m: float = VLP16.min_range_m,
    max_range_m: float = VLP16.max_range_m,
    parallax_filter: bool = False,
) -> ProjectedPoints:
    """The LiDAR returns the camera sees: :func:`project_points`, then optionally the parallax
    filter (:func:`parallax_occluded`). One entry per occupied pixel; ``index`` carries per-point
    attributes (firing time) into the image. Arguments as for :func:`points_to_depth`."""
    proj = project_points(
        points_lidar, camera, T_cam_lidar, min_range_m=min_range_m, max_range_m=max_range_m
    )
    if parallax_filter and len(proj):
        keep = ~parallax_occluded(proj, camera, T_cam_lidar.t)
        log.debug("parallax filter removed %d of %d points", len(proj) - int(keep.sum()), len(proj))
        proj = ProjectedPoints(
            proj.rows[keep], proj.cols[keep], proj.depth_m[keep], proj.index[keep]
        )
    return proj


def points_to_depth(
    points_lidar: np.ndarray,
    camera: PinholeCamera,
    T_cam_lidar: RigidTransform,
    *,
    min_range_m: float = VLP16.min_range_m,
    max_range_m: float = VLP16.max_range_m,
    parallax_filter: bool = False,
) -> np.ndarray:
    """Sparse metric depth image from one LiDAR cloud (:func:`visible_points` as an image).

    The whole cloud → stored-depth pipeline (range limits, completion, clipping) is
    :func:`tirdtrack.convert.depth.cloud_to_depth`, built on this.

    Args:
        points_lidar: ``(N, 3+)`` float, metres, LiDAR frame (x, y, z first).
        camera: target camera (intrinsics, distortion, size ``H × W``).
        T_cam_lidar: LiDAR → camera transform.
        min_range_m, max_range_m: LiDAR range limits (Euclidean, from the LiDAR).
        parallax_filter: drop background points that show through foreground edges because the
            LiDAR and camera centres differ (module docstring).

    Returns:
        ``(H, W)`` float32, camera-frame **z** in metres (not Euclidean range), 0 = no return.
    """
    proj = visible_points(
        points_lidar,
        camera,
        T_cam_lidar,
        min_range_m=min_range_m,
        max_range_m=max_range_m,
        parallax_filter=parallax_filter,
    )
    return proj.to_image(camera.height, camera.width)


def depth_to_points(depth_m: np.ndarray, camera: PinholeCamera) -> np.ndarray:
    """Back-project every valid pixel of a depth image: ``(M, 3)`` float64 camera-frame points.

    Inverse of :func:`points_to_depth` up to pixel rounding (pixel centres, distortion removed).
    """
    depth_m = np.asarray(depth_m)
    rows, cols = np.nonzero(depth_m > 0)
    uv = np.stack([cols, rows], axis=1).astype(np.float64)
    return camera.unproject(uv, depth_m[rows, cols])

"""Vectorised analytic ray casting: axis-aligned boxes, a room shell, capsules and ellipsoids.

Rays live on a 2-D grid (:class:`RayGrid`): the camera's pixels, or one azimuth sector of the
VLP-16 (rings × firings). Every primitive is tested only against the rays inside its projected
rectangle on that grid (bounding-box culling): the primitive's world AABB corners are mapped into
the grid's *panel* frame (a pinhole-like frame, z forward), where ``x/z`` and ``y/z`` of a convex
polytope take their extremes at vertices (a linear-fractional map), so the rectangle of rows and
columns whose rays reach those normalised coordinates is a conservative bound. Each grid stores
the per-row and per-column ranges of its own rays' normalised coordinates, which makes the bound
exact for distorted cameras and for the slightly curved LiDAR scanlines alike.

Distances ``t`` are along each ray's direction vector as given: camera rays have ``z_cam = 1``
so ``t`` is the depth along the optical axis; LiDAR rays are unit vectors so ``t`` is the range.
All arithmetic is float32 (millimetre precision at 100 m is ample for 2 mm LiDAR LSBs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = [
    "AABB",
    "Capsule",
    "Ellipsoid",
    "HitBuffer",
    "Primitive",
    "RayGrid",
    "RoomShell",
    "cast_body",
    "cast_into",
]

_EPS = np.float32(1e-4)
_F32 = np.float32
_NEAR = 1e-3
#: The 12 edges of a box as pairs of corner indices (corner k has bits x, y, z = k>>2, k>>1, k).
_EDGES = np.array([(i, i | b) for i in range(8) for b in (1, 2, 4) if not i & b])
#: Corner k of a box takes lo/hi (0/1) per axis from the bits of k.
_CORNER_BITS = np.array([[k >> 2 & 1, k >> 1 & 1, k & 1] for k in range(8)])


@dataclass
class RayGrid:
    """A grid of rays in the world frame with the culling data of its panel frame.

    Attributes:
        dx, dy, dz: ``(R, C)`` float32 world-frame direction components.
        ox, oy, oz: origins, floats (one centre) or ``(R, C)`` float32 arrays (per-ray origins).
        R_panel_world: ``(3, 3)`` rotation world → panel frame (z forward along the grid's centre).
        c_panel: ``(3,)`` world position the panel frame is centred on (for culling).
        col_lo, col_hi: ``(C,)`` min / max of ``x/z`` (panel frame) over each column's rays.
        row_lo, row_hi: ``(R,)`` min / max of ``y/z`` over each row's rays.
        pad: rows/columns added around each culling rectangle (origin motion, per-ray origins).
        margin_m: world AABBs are inflated by this before culling (per-ray origins move).
        bounds_xy: ``(col_lo, col_hi, row_lo, row_hi)`` if already known; else computed from the
            rays: per column / row the min and max of ``x/z`` / ``y/z`` in the panel frame.
    """

    dx: np.ndarray
    dy: np.ndarray
    dz: np.ndarray
    ox: float | np.ndarray
    oy: float | np.ndarray
    oz: float | np.ndarray
    R_panel_world: np.ndarray
    c_panel: np.ndarray
    pad: int = 0
    margin_m: float = 0.0
    bounds_xy: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.bounds_xy is not None:
            # Precomputed (col_lo, col_hi, row_lo, row_hi): a rig whose panel moves with its rays.
            self.col_lo, self.col_hi, self.row_lo, self.row_hi = self.bounds_xy
            return
        d = np.stack([self.dx, self.dy, self.dz], axis=-1).astype(np.float64) @ self.R_panel_world.T
        if np.any(d[..., 2] <= 1e-6):
            raise ValueError("ray grid: every ray must point into the panel's front half-space")
        xn = d[..., 0] / d[..., 2]
        yn = d[..., 1] / d[..., 2]
        self.col_lo, self.col_hi = xn.min(axis=0), xn.max(axis=0)
        self.row_lo, self.row_hi = yn.min(axis=1), yn.max(axis=1)

    @property
    def shape(self) -> tuple[int, int]:
        return self.dx.shape

    def rects(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Culling rectangles of ``P`` boxes ``[lo, hi]`` (each ``(P, 3)``) at once.

        Returns ``(P, 4)`` int64 ``r0, r1, c0, c1`` (rows ``[r0, r1)``, columns ``[c0, c1)``);
        empty (``r0 == r1``) when no ray can hit (boxes wholly behind the panel plane included);
        a box partly behind it is bounded by the plane section (exact for a convex box).
        """
        R, C = self.shape
        m = self.margin_m
        lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3) - m
        hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3) + m
        both = np.stack([lo, hi], axis=1)  # (P, 2, 3)
        corners = np.stack([both[:, _CORNER_BITS[:, a], a] for a in range(3)], axis=-1)
        p = (corners - self.c_panel) @ self.R_panel_world.T  # (P, 8, 3)
        front = p[..., 2] > _NEAR
        pts, ok = p, front
        partial = front.any(1) & ~front.all(1)
        if partial.any():
            # A box partly behind the panel plane: its visible part is bounded by the corners
            # in front and the points where its 12 edges cross the plane z = _NEAR (convexity).
            a, b = p[:, _EDGES[:, 0]], p[:, _EDGES[:, 1]]
            za, zb = a[..., 2], b[..., 2]
            crosses = (za - _NEAR) * (zb - _NEAR) < 0
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.where(crosses, (_NEAR - za) / (zb - za), 0.0)
            pts = np.concatenate([p, a + f[..., None] * (b - a)], axis=1)
            ok = np.concatenate([front, crosses], axis=1)
        zz = np.where(ok, np.maximum(pts[..., 2], _NEAR), 1.0)
        xn = pts[..., 0] / zz
        yn = pts[..., 1] / zz
        xmin = np.where(ok, xn, np.inf).min(1)
        xmax = np.where(ok, xn, -np.inf).max(1)
        ymin = np.where(ok, yn, np.inf).min(1)
        ymax = np.where(ok, yn, -np.inf).max(1)
        # The eye inside the (inflated) box sees it everywhere.
        inside = np.all((self.c_panel >= lo) & (self.c_panel <= hi), axis=1)
        out = np.zeros((len(lo), 4), dtype=np.int64)
        for (first, last), lo_b, hi_b, vmin, vmax, n in (
            ((0, 1), self.row_lo, self.row_hi, ymin, ymax, R),
            ((2, 3), self.col_lo, self.col_hi, xmin, xmax, C),
        ):
            hit = (hi_b[None] >= vmin[:, None]) & (lo_b[None] <= vmax[:, None])
            any_ok = hit.any(1)
            i0 = np.argmax(hit, axis=1)
            i1 = n - np.argmax(hit[:, ::-1], axis=1)
            out[:, first] = np.where(any_ok, np.maximum(i0 - self.pad, 0), 0)
            out[:, last] = np.where(any_ok, np.minimum(i1 + self.pad, n), 0)
        empty = (out[:, 0] >= out[:, 1]) | (out[:, 2] >= out[:, 3])
        out[empty] = 0
        out[inside] = (0, R, 0, C)
        return out

    def rect(self, lo: np.ndarray, hi: np.ndarray) -> tuple[int, int, int, int] | None:
        """The culling rectangle of one box (:meth:`rects`), ``None`` when it is empty."""
        r0, r1, c0, c1 = (int(v) for v in self.rects(lo, hi)[0])
        return None if r0 >= r1 or c0 >= c1 else (r0, r1, c0, c1)

    def view(self, r: tuple[int, int, int, int]) -> tuple:
        """Origins and directions of the rays in rectangle ``r`` (views, no copies)."""
        r0, r1, c0, c1 = r
        sl = (slice(r0, r1), slice(c0, c1))

        def sub(a: float | np.ndarray) -> float | np.ndarray:
            return a[sl] if isinstance(a, np.ndarray) else a

        return (sub(self.ox), sub(self.oy), sub(self.oz), self.dx[sl], self.dy[sl], self.dz[sl])


class Primitive(Protocol):
    """A surface that rays can hit."""

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World AABB ``(lo, hi)`` enclosing the surface."""
        ...

    def intersect(self, ox, oy, oz, dx, dy, dz) -> np.ndarray:
        """Nearest positive hit distance per ray (float32, ``inf`` on a miss)."""
        ...


@dataclass(frozen=True)
class AABB:
    """World-axis-aligned solid box ``[lo, hi]`` seen from outside (desks, cabinets, radiators)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.lo, dtype=np.float64), np.asarray(self.hi, dtype=np.float64)

    def intersect(self, ox, oy, oz, dx, dy, dz) -> np.ndarray:
        # Slab test; fmin/fmax ignore the nan of 0·inf on rays parallel to a face plane.
        tnear = None
        tfar = None
        with np.errstate(divide="ignore", invalid="ignore"):
            for o, d, lo, hi in (
                (ox, dx, self.lo[0], self.hi[0]),
                (oy, dy, self.lo[1], self.hi[1]),
                (oz, dz, self.lo[2], self.hi[2]),
            ):
                inv = _F32(1.0) / d
                t1 = (_F32(lo) - o) * inv
                t2 = (_F32(hi) - o) * inv
                a, b = np.fmin(t1, t2), np.fmax(t1, t2)
                tnear = a if tnear is None else np.fmax(tnear, a)
                tfar = b if tfar is None else np.fmin(tfar, b)
        hit = (tnear <= tfar) & (tnear > _EPS)
        return np.where(hit, tnear, np.inf).astype(np.float32, copy=False)


@dataclass(frozen=True)
class RoomShell:
    """The inside of a box room: every ray from inside exits through one of six faces.

    ``intersect_faces`` also returns which face: 0 x-lo, 1 x-hi, 2 y-lo, 3 y-hi, 4 floor (z-lo),
    5 ceiling (z-hi).
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.lo, dtype=np.float64), np.asarray(self.hi, dtype=np.float64)

    def intersect_faces(self, ox, oy, oz, dx, dy, dz) -> tuple[np.ndarray, np.ndarray]:
        ts = []
        with np.errstate(divide="ignore", invalid="ignore"):
            for o, d, lo, hi in (
                (ox, dx, self.lo[0], self.hi[0]),
                (oy, dy, self.lo[1], self.hi[1]),
                (oz, dz, self.lo[2], self.hi[2]),
            ):
                # Exit distance along this axis: towards hi when d > 0, towards lo otherwise;
                # a ray parallel to the faces (d = 0) never exits through them.
                t = np.where(d > 0, (_F32(hi) - o) / d, (_F32(lo) - o) / d)
                ts.append(np.where(t > 0, t, np.inf))
        tx, ty, tz = ts
        tyz = np.minimum(ty, tz)
        tmin = np.minimum(tx, tyz)
        x_first = tx <= tyz
        y_first = ty <= tz
        face = np.where(x_first, dx > 0, np.where(y_first, 2 + (dy > 0), 4 + (dz > 0)))
        return tmin.astype(np.float32, copy=False), face.astype(np.int32)

    def intersect(self, ox, oy, oz, dx, dy, dz) -> np.ndarray:
        return self.intersect_faces(ox, oy, oz, dx, dy, dz)[0]


@dataclass(frozen=True)
class Capsule:
    """Segment ``p0``–``p1`` swept by a sphere of ``radius`` (limbs, pipes, chair legs)."""

    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    radius: float

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        a, b = np.asarray(self.p0), np.asarray(self.p1)
        return np.minimum(a, b) - self.radius, np.maximum(a, b) + self.radius

    def intersect(self, ox, oy, oz, dx, dy, dz) -> np.ndarray:
        a = np.asarray(self.p0, dtype=np.float64)
        axis = np.asarray(self.p1, dtype=np.float64) - a
        length = float(np.linalg.norm(axis))
        u = axis / max(length, 1e-9)
        r2 = _F32(self.radius**2)
        # Ray relative to p0; split into components along and across the axis.
        wx, wy, wz = ox - _F32(a[0]), oy - _F32(a[1]), oz - _F32(a[2])
        wu = wx * _F32(u[0]) + wy * _F32(u[1]) + wz * _F32(u[2])
        du = dx * _F32(u[0]) + dy * _F32(u[1]) + dz * _F32(u[2])
        dd = dx * dx + dy * dy + dz * dz
        wd = wx * dx + wy * dy + wz * dz
        ww = wx * wx + wy * wy + wz * wz
        # |w⊥ + t d⊥|² = r² with w⊥·d⊥ = wd − wu·du etc.
        qa = dd - du * du
        qb = wd - wu * du
        disc = qb * qb - qa * (ww - wu * wu - r2)
        out = np.full(np.shape(disc), np.inf, dtype=np.float32)
        # Only rays that meet the infinite cylinder can meet the capsule inside it: finish the
        # test on those few (a limb covers a small part of its own bounding rectangle).
        sel = disc >= 0
        if not sel.any():
            return out

        def take(v):
            return v[sel] if np.ndim(v) else v

        disc, qa, qb, wu, du, dd = (take(v) for v in (disc, qa, qb, wu, du, dd))
        wx, wy, wz, dx, dy, dz = (take(v) for v in (wx, wy, wz, dx, dy, dz))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_cyl = (-qb - np.sqrt(disc)) / qa
            y = wu + t_cyl * du
            body = (y >= 0) & (y <= _F32(length)) & (t_cyl > _EPS)
            # Outside the segment the hit, if any, is on the end sphere of that side.
            # A ray parallel to the axis has no cylinder solution: it meets the end it runs to.
            cap_far = np.where(np.isfinite(y), y > _F32(length), du < 0)
            cx = np.where(cap_far, wx - _F32(axis[0]), wx)
            cy = np.where(cap_far, wy - _F32(axis[1]), wy)
            cz = np.where(cap_far, wz - _F32(axis[2]), wz)
            sb = cx * dx + cy * dy + cz * dz
            sc = cx * cx + cy * cy + cz * cz - r2
            sdisc = sb * sb - dd * sc
            t_cap = (-sb - np.sqrt(sdisc)) / dd
            cap = (sdisc >= 0) & (t_cap > _EPS)
        out[sel] = np.where(body, t_cyl, np.where(cap, t_cap, np.inf))
        return out


@dataclass(frozen=True)
class Ellipsoid:
    """Ellipsoid with centre, rotation ``R`` (columns = local axes in world) and semi-axes."""

    center: tuple[float, float, float]
    R: np.ndarray
    semi_axes: tuple[float, float, float]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # Half-extent along world axis i: |R_i· diag(s)| (exact for a rotated ellipsoid).
        ext = np.sqrt(((np.asarray(self.R) * np.asarray(self.semi_axes)) ** 2).sum(axis=1))
        c = np.asarray(self.center, dtype=np.float64)
        return c - ext, c + ext

    def intersect(self, ox, oy, oz, dx, dy, dz) -> np.ndarray:
        M = (np.asarray(self.R).T / np.asarray(self.semi_axes)[:, None]).astype(np.float32)
        c = self.center
        px, py, pz = ox - _F32(c[0]), oy - _F32(c[1]), oz - _F32(c[2])
        lo = [M[i, 0] * px + M[i, 1] * py + M[i, 2] * pz for i in range(3)]
        ld = [M[i, 0] * dx + M[i, 1] * dy + M[i, 2] * dz for i in range(3)]
        qa = ld[0] * ld[0] + ld[1] * ld[1] + ld[2] * ld[2]
        qb = lo[0] * ld[0] + lo[1] * ld[1] + lo[2] * ld[2]
        qc = lo[0] * lo[0] + lo[1] * lo[1] + lo[2] * lo[2] - _F32(1.0)
        disc = qb * qb - qa * qc
        out = np.full(np.shape(disc), np.inf, dtype=np.float32)
        sel = disc >= 0
        if sel.any():
            t = (-qb[sel] - np.sqrt(disc[sel])) / qa[sel]
            out[sel] = np.where(t > _EPS, t, np.inf)
        return out


@dataclass
class HitBuffer:
    """Nearest hit per ray: distance ``t`` (float32, ``inf`` = none) and id (int32, −1 = none)."""

    t: np.ndarray
    ids: np.ndarray

    @classmethod
    def empty(cls, shape: tuple[int, int]) -> HitBuffer:
        return cls(np.full(shape, np.inf, dtype=np.float32), np.full(shape, -1, dtype=np.int32))

    def copy(self) -> HitBuffer:
        return HitBuffer(self.t.copy(), self.ids.copy())


def cast_into(
    buf: HitBuffer,
    grid: RayGrid,
    prims: list[Primitive],
    ids: list[int] | np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> HitBuffer:
    """Z-buffer ``prims`` into ``buf`` in place (nearest wins) and return it.

    A :class:`RoomShell` fills its face ids as ``ids[k] + face`` (six consecutive ids).
    ``bounds``: the primitives' world AABBs ``(lo, hi)``, each ``(P, 3)``, if already known
    (static scenes compute them once).
    """
    if bounds is None:
        bb = [p.bounds() for p in prims]
        bounds = (np.array([b[0] for b in bb]), np.array([b[1] for b in bb]))
    rects = grid.rects(*bounds) if prims else np.zeros((0, 4), np.int64)
    for prim, pid, (r0, r1, c0, c1) in zip(prims, ids, rects.tolist(), strict=True):
        if isinstance(prim, RoomShell):
            t, face = prim.intersect_faces(grid.ox, grid.oy, grid.oz, grid.dx, grid.dy, grid.dz)
            m = t < buf.t
            buf.t[m] = t[m]
            buf.ids[m] = pid + face[m]
            continue
        if r0 >= r1:
            continue
        t = prim.intersect(*grid.view((r0, r1, c0, c1)))
        sub_t = buf.t[r0:r1, c0:c1]
        m = t < sub_t
        if m.any():
            sub_t[m] = t[m]
            buf.ids[r0:r1, c0:c1][m] = pid
    return buf


def _capsules_t(caps: list[Capsule], ox, oy, oz, dx, dy, dz) -> np.ndarray:
    """``(K, n)`` hit distances of ``K`` capsules for ``n`` rays (flat arrays), all at once."""
    p0 = np.array([c.p0 for c in caps], dtype=np.float64)
    axis = np.array([c.p1 for c in caps], dtype=np.float64) - p0
    length = np.maximum(np.linalg.norm(axis, axis=1), 1e-9)
    u = (axis / length[:, None]).astype(np.float32)
    r2 = np.array([c.radius**2 for c in caps], np.float32)[:, None]
    p0 = p0.astype(np.float32)
    axis = axis.astype(np.float32)
    length = length.astype(np.float32)[:, None]
    wx, wy, wz = ox - p0[:, :1], oy - p0[:, 1:2], oz - p0[:, 2:3]
    wu = wx * u[:, :1] + wy * u[:, 1:2] + wz * u[:, 2:3]
    du = dx * u[:, :1] + dy * u[:, 1:2] + dz * u[:, 2:3]
    dd = dx * dx + dy * dy + dz * dz
    wd = wx * dx + wy * dy + wz * dz
    ww = wx * wx + wy * wy + wz * wz
    qa = dd - du * du
    qb = wd - wu * du
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = qb * qb - qa * (ww - wu * wu - r2)
        t_cyl = (-qb - np.sqrt(disc)) / qa
        y = wu + t_cyl * du
        body = (disc >= 0) & (y >= 0) & (y <= length) & (t_cyl > _EPS)
        cap_far = np.where(np.isfinite(y), y > length, du < 0)
        cx = np.where(cap_far, wx - axis[:, :1], wx)
        cy = np.where(cap_far, wy - axis[:, 1:2], wy)
        cz = np.where(cap_far, wz - axis[:, 2:3], wz)
        sb = cx * dx + cy * dy + cz * dz
        sdisc = sb * sb - dd * (cx * cx + cy * cy + cz * cz - r2)
        t_cap = (-sb - np.sqrt(sdisc)) / dd
        cap = (disc >= 0) & (sdisc >= 0) & (t_cap > _EPS)
    return np.where(body, t_cyl, np.where(cap, t_cap, np.inf))


def _ellipsoids_t(ells: list[Ellipsoid], ox, oy, oz, dx, dy, dz) -> np.ndarray:
    """``(K, n)`` hit distances of ``K`` ellipsoids for ``n`` rays (flat arrays)."""
    M = np.stack([np.asarray(e.R).T / np.asarray(e.semi_axes)[:, None] for e in ells])
    M = M.astype(np.float32)  # (K, 3, 3): world offset → unit-sphere coordinates
    c = np.array([e.center for e in ells], np.float32)
    px, py, pz = ox - c[:, :1], oy - c[:, 1:2], oz - c[:, 2:3]
    qa = qb = qc = 0.0
    for i in range(3):
        lo = M[:, i, :1] * px + M[:, i, 1:2] * py + M[:, i, 2:3] * pz
        ld = M[:, i, :1] * dx + M[:, i, 1:2] * dy + M[:, i, 2:3] * dz
        qa = qa + ld * ld
        qb = qb + lo * ld
        qc = qc + lo * lo
    with np.errstate(invalid="ignore"):
        disc = qb * qb - qa * (qc - 1.0)
        t = (-qb - np.sqrt(disc)) / qa
    return np.where((disc >= 0) & (t > _EPS), t, np.inf)


def cast_batched(
    buf: HitBuffer, grid: RayGrid, prims: list[Capsule | Ellipsoid], ids: list[int]
) -> HitBuffer:
    """Like :func:`cast_into` for one articulated body, testing all its parts at once.

    All parts share the body's culling rectangle and are evaluated as ``(parts, rays)`` arrays:
    a few dozen array operations in total instead of a few dozen per part, which wins where the
    rectangle holds few rays (the VLP-16's coarse grid).
    """
    bb = [p.bounds() for p in prims]
    r0, r1, c0, c1 = (
        int(v)
        for v in grid.rects(np.min([b[0] for b in bb], axis=0), np.max([b[1] for b in bb], axis=0))[
            0
        ]
    )
    if r0 >= r1 or c0 >= c1:
        return buf
    ox, oy, oz, dx, dy, dz = (
        np.ravel(v)[None] if np.ndim(v) else v for v in grid.view((r0, r1, c0, c1))
    )
    groups = [(Capsule, _capsules_t), (Ellipsoid, _ellipsoids_t)]
    best_t = np.full(((r1 - r0) * (c1 - c0)), np.inf, np.float32)
    best_id = np.full(best_t.shape, -1, np.int32)
    for cls, fn in groups:
        sel = [k for k, p in enumerate(prims) if isinstance(p, cls)]
        if not sel:
            continue
        t = fn([prims[k] for k in sel], ox, oy, oz, dx, dy, dz)
        k = np.argmin(t, axis=0)
        tk = t[k, np.arange(t.shape[1])]
        better = tk < best_t
        best_t[better] = tk[better]
        best_id[better] = np.asarray([ids[j] for j in sel], np.int32)[k[better]]
    shape = (r1 - r0, c1 - c0)
    sub_t = buf.t[r0:r1, c0:c1]
    m = best_t.reshape(shape) < sub_t
    sub_t[m] = best_t.reshape(shape)[m]
    buf.ids[r0:r1, c0:c1][m] = best_id.reshape(shape)[m]
    return buf


#: largest body rectangle (rays) that :func:`cast_body` tests all parts on at once; beyond it
#: (a person close to the camera) the per-part rectangles of :func:`cast_into` hold far fewer
#: rays than ``parts × rectangle`` and the part-by-part test is faster
BODY_BATCH_MAX_RAYS = 2500


def cast_body(
    buf: HitBuffer, grid: RayGrid, prims: list[Capsule | Ellipsoid], ids: list[int]
) -> HitBuffer:
    """Exactly :func:`cast_into` for one articulated body, faster where the body is small.

    All parts are tested together on the body's rectangle when it holds at most
    :data:`BODY_BATCH_MAX_RAYS` rays (a few dozen array operations instead of a few dozen per
    part: numpy's per-call cost dominates on the few hundred rays of a limb). The result is
    the same buffer, bit for bit: the per-part tests do the same float32 operations ray by ray,
    each part only counts inside its own culling rectangle, and the earliest part wins a tie,
    as it does when the parts are z-buffered one after the other.
    """
    if not prims:
        return buf
    bb = [p.bounds() for p in prims]
    lo, hi = np.array([b[0] for b in bb]), np.array([b[1] for b in bb])
    rects = grid.rects(lo, hi)
    live = rects[:, 0] < rects[:, 1]
    if not live.any():
        return buf
    r0, c0 = rects[live, 0].min(), rects[live, 2].min()
    r1, c1 = rects[live, 1].max(), rects[live, 3].max()
    n = int((r1 - r0) * (c1 - c0))
    if n > BODY_BATCH_MAX_RAYS:
        return cast_into(buf, grid, prims, ids, bounds=(lo, hi))
    r0, r1, c0, c1 = int(r0), int(r1), int(c0), int(c1)
    ox, oy, oz, dx, dy, dz = (
        np.ravel(v)[None] if np.ndim(v) else v for v in grid.view((r0, r1, c0, c1))
    )
    t = np.full((len(prims), n), np.inf, np.float32)
    for cls, fn in ((Capsule, _capsules_t), (Ellipsoid, _ellipsoids_t)):
        sel = [k for k, p in enumerate(prims) if isinstance(p, cls) and live[k]]
        if sel:
            t[sel] = fn([prims[k] for k in sel], ox, oy, oz, dx, dy, dz)
    # Each part counts only inside its own rectangle (as in cast_into).
    rr = np.repeat(np.arange(r0, r1), c1 - c0)
    cc = np.tile(np.arange(c0, c1), r1 - r0)
    inside = (
        (rr >= rects[:, :1]) & (rr < rects[:, 1:2]) & (cc >= rects[:, 2:3]) & (cc < rects[:, 3:4])
    )
    t[~inside] = np.inf
    k = np.argmin(t, axis=0)  # the first of equal distances: the earliest part
    tk = t[k, np.arange(n)].reshape(r1 - r0, c1 - c0)
    sub_t = buf.t[r0:r1, c0:c1]
    m = tk < sub_t
    sub_t[m] = tk[m]
    buf.ids[r0:r1, c0:c1][m] = np.asarray(ids, np.int32)[k.reshape(tk.shape)][m]
    return buf

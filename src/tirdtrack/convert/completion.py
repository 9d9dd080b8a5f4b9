"""Sparse 16-beam LiDAR depth → dense depth, metric throughout (never rescaled per frame).

Two morphological pipelines in the style of IP-Basic (Ku et al., CRV 2018, ``fill_in_fast``; the
reference lidar-and-sensors.md §3.1 describes it, this is our own implementation of that
description):

* :func:`ip_basic_fast` — the **baseline**, IP-Basic's default KITTI kernels: invert, 5×5 diamond
  dilation, 5×5 close, 7×7 fill of empty pixels, extrapolate each column's top value upwards,
  31×31 fill, 5×5 median, 5×5 Gaussian on valid pixels, re-invert.
* :func:`complete_depth` — kernels shaped for a 16-beam sensor. A VLP-16's scanlines are 2° apart,
  ≈10 px at 256×192 (§3.3), against 4–6 px for KITTI's 64 beams, so 5-px-tall kernels leave the
  gaps between scanlines to the crude large fills. Here the dilation and closing kernels are
  ``beam_gap + 1`` pixels tall (each scanline's value reaches half-way to the next, where the one
  from the other side takes over: near surfaces win ties because depth is inverted) and narrow
  (points are ≈1 px apart along a scanline). Rows below the lowest scanline, which a 30° LiDAR
  never reaches in a 38° camera, are extrapolated in *inverse* depth from the two lowest valid
  samples of each column: on a flat floor ``1/Z`` is linear in the image row, so this is exact
  there, where copying the last value (IP-Basic) overestimates depth. Rows above the top scanline
  copy the column's top value (walls: constant depth for a fronto-parallel wall).

* :func:`complete_depth_guided` — slower (≈3 ms), more accurate: along each image column the gap
  between two scanline samples is interpolated linearly in *inverse* depth (exact for any plane:
  floors and walls lose the staircase of a dilation) when both samples lie on one surface (similar
  depths, or a third sample beyond them continues the same line in inverse depth); across a depth
  edge each pixel takes the sample whose **thermal** value (the guide image, 3×3-smoothed)
  is closer to its own — a warm person against a cooler wall tells where the silhouette runs
  between scanlines — or, without a guide, the nearer sample row (the midpoint split).

All return ``(H, W)`` float32 metres with 0 where no estimate exists (e.g. a column with no point).
:func:`sparse_with_mask` gives the alternative output: the sparse map and its validity mask.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.lidar import VLP16

__all__ = [
    "beam_gap_px",
    "complete_depth",
    "complete_depth_guided",
    "ip_basic_fast",
    "sparse_with_mask",
]

#: IP-Basic's inversion constant (metres): inverted value = MAX_DEPTH_M − depth, so a grey-level
#: dilation (max filter) prefers the *nearest* surface.
MAX_DEPTH_M = 100.0
_VALID_M = 0.1

_DIAMOND_5 = np.array(
    [
        [0, 0, 1, 0, 0],
        [0, 1, 1, 1, 0],
        [1, 1, 1, 1, 1],
        [0, 1, 1, 1, 0],
        [0, 0, 1, 0, 0],
    ],
    dtype=np.uint8,
)


def beam_gap_px(camera: PinholeCamera, beam_spacing_deg: float = VLP16.beam_spacing_deg) -> float:
    """Vertical pixel distance between adjacent scanlines at the image centre.

    VLP-16: 2.0°; Puck Hi-Res: 1.33° (reference §1.1). At 256×192 with fy ≈ 274.5: ≈9.6 px.
    """
    return float(camera.fy * math.tan(math.radians(beam_spacing_deg)))


def sparse_with_mask(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sparse map unchanged (float32 metres) and its validity mask ``(H, W)`` bool."""
    d = np.asarray(depth_m, dtype=np.float32)
    return d, d > 0


def _check(depth_m: np.ndarray) -> np.ndarray:
    d = np.asarray(depth_m, dtype=np.float32)
    if d.ndim != 2:
        raise ValueError(f"depth completion: expected an (H, W) map, got shape {d.shape}")
    # One pass: max() propagates NaN, and catches +inf and out-of-range depths.
    mx = float(d.max()) if d.size else 0.0
    if not mx <= MAX_DEPTH_M:
        if not np.isfinite(d).all():
            raise ValueError("depth completion: the depth map contains NaN/inf (0 means no return)")
        raise ValueError(f"depth completion: depths beyond {MAX_DEPTH_M} m are not supported")
    return d


def _invert(d: np.ndarray) -> np.ndarray:
    inv = np.float32(MAX_DEPTH_M) - d
    inv *= d > _VALID_M
    return inv


def _reinvert(inv: np.ndarray) -> np.ndarray:
    return _invert(inv)  # the same map: MAX − x on valid pixels, 0 elsewhere


def _fill_empty(inv: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Empty pixels take the kernel-window maximum (the nearest surface); others are kept.

    Modifies and returns ``inv`` (a masked ``cv2.copyTo`` is ~1.5x faster than ``np.where``).
    """
    cv2.copyTo(cv2.dilate(inv, kernel), (inv < _VALID_M).view(np.uint8), inv)
    return inv


def _rows(h: int) -> np.ndarray:
    return np.arange(h, dtype=np.int16)[:, None]


def _extend_top(inv: np.ndarray, band: int | None = None) -> np.ndarray:
    """Copy each column's top-most valid value to all rows above it (IP-Basic extrapolation).

    Only the first ``band`` rows are searched (default: all); a column with no value there is
    left for the final hole fill. Modifies and returns ``inv``.
    """
    H, W = inv.shape
    b = H if band is None else max(1, min(H, band))
    part = inv[:b]
    rows = _rows(b)
    # max over rows of valid·(b − row) is b − (top-most valid row); 0 for an empty column.
    top = b - ((part > _VALID_M) * (np.int16(b) - rows)).max(axis=0)
    top_val = part[np.minimum(top, b - 1), np.arange(W)] * (top < b)
    inv[:b] = np.where(rows < top[None, :], top_val[None, :], part)
    return inv


def _fill_remaining(out: np.ndarray, radius: int = 15) -> np.ndarray:
    """Fill the holes left at the end with the nearest surface in a ``(2r+1)²`` window.

    Only the bounding box of the holes (plus the radius) is processed, which gives the same result
    as a full-image dilation: usually a few dozen pixels remain (columns without returns near the
    bottom) and a full 31×31 pass would cost more than the rest of the completion. Modifies and
    returns ``out``.
    """
    holes = out <= 0
    rows = np.flatnonzero(holes.any(axis=1))
    if rows.size == 0:
        return out
    cols = np.flatnonzero(holes.any(axis=0))
    H, W = out.shape
    r0, r1 = max(0, int(rows[0]) - radius), min(H, int(rows[-1]) + radius + 1)
    c0, c1 = max(0, int(cols[0]) - radius), min(W, int(cols[-1]) + radius + 1)
    k = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    out[r0:r1, c0:c1] = _reinvert(_fill_empty(_invert(out[r0:r1, c0:c1]), k))
    return out


def _occupied_rows(sparse: np.ndarray) -> np.ndarray:
    """Indices of the rows holding at least one sample."""
    return np.flatnonzero(sparse.max(axis=1) > 0)


def _extend_bottom_inverse_linear(
    d: np.ndarray,
    sparse: np.ndarray,
    min_m: float,
    beam_gap: float,
    occupied: np.ndarray | None = None,
) -> np.ndarray:
    """Fill rows below each column's lowest *sparse* sample, linear in ``1/Z`` along the column.

    The slope comes from the two lowest sparse samples of the column when they are at least
    3 rows apart and ``1/Z`` grows downwards (a floor); otherwise the last value is copied. Only
    samples within four scanline gaps of the image's lowest sample are considered (the bottom
    scanlines), which keeps the work to a band of rows. Modifies and returns ``d``.
    """
    H, W = d.shape
    if occupied is None:
        occupied = _occupied_rows(sparse)
    if occupied.size == 0:
        return d
    b0 = max(0, int(occupied[-1]) - int(4 * beam_gap))
    band = sparse[b0:]
    rows1 = np.arange(1, H - b0 + 1, dtype=np.int16)[:, None]
    valid = band > 0
    # Lowest valid row + 1 per column within the band (0 = none), by a max over valid·(row + 1).
    r1p = (valid * rows1).max(axis=0)
    has = r1p > 0
    r1 = r1p.astype(np.int64) - 1
    # Second-lowest: the same over the rows strictly above r1.
    r2p = ((valid & (rows1 <= r1[None, :])) * rows1).max(axis=0)
    r2 = r2p.astype(np.int64) - 1
    cols = np.arange(W)
    inv1 = 1.0 / np.maximum(band[np.maximum(r1, 0), cols], 1e-3)
    inv2 = 1.0 / np.maximum(band[np.maximum(r2, 0), cols], 1e-3)
    drow = (r1 - r2).astype(np.float32)
    slope = np.where((r2 >= 0) & (drow >= 3), (inv1 - inv2) / np.maximum(drow, 1.0), 0.0)
    slope = np.maximum(slope, 0.0).astype(np.float32)
    start = int(r1[has].min()) + 1 if has.any() else H - b0
    if start + b0 >= H:
        return d
    sub_rows = np.arange(start, H - b0, dtype=np.float32)[:, None]
    r1f = r1.astype(np.float32)[None, :]  # float32 throughout: int64 would promote to float64
    ext = np.float32(1.0) / (inv1.astype(np.float32)[None, :] + slope[None, :] * (sub_rows - r1f))
    np.clip(ext, min_m, MAX_DEPTH_M, out=ext)
    below = (sub_rows > r1f) & has[None, :]
    d[b0 + start :] = np.where(below, ext, d[b0 + start :])
    return d


def ip_basic_fast(depth_m: np.ndarray, *, extrapolate: bool = True) -> np.ndarray:
    """Baseline: IP-Basic ``fill_in_fast`` with its default (KITTI, 64-beam) kernels.

    Args:
        depth_m: ``(H, W)`` float32 metres, 0 = no return.
        extrapolate: extend column tops upwards and fill the rest with a 31×31 dilation.

    Returns:
        ``(H, W)`` float32 metres, 0 where nothing could be filled.
    """
    inv = _invert(_check(depth_m))
    inv = cv2.dilate(inv, _DIAMOND_5)
    inv = cv2.morphologyEx(inv, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    inv = _fill_empty(inv, np.ones((7, 7), np.uint8))
    if extrapolate:
        inv = _extend_top(inv)
        inv = _fill_empty(inv, np.ones((31, 31), np.uint8))
    inv = cv2.medianBlur(inv, 5)
    inv = np.where(inv > _VALID_M, cv2.GaussianBlur(inv, (5, 5), 0), inv)
    return _reinvert(inv)


def complete_depth(
    depth_m: np.ndarray,
    *,
    beam_gap: float = 10.0,
    width_px: int = 3,
    extrapolate: bool = True,
    smooth: bool = False,
    min_depth_m: float = 0.5,
) -> np.ndarray:
    """Dense depth from a sparse 16-beam map (module docstring).

    Args:
        depth_m: ``(H, W)`` float32 metres, 0 = no return.
        beam_gap: pixel spacing between scanlines (:func:`beam_gap_px`); sets kernel heights.
        width_px: dilation/close kernel width (odd), ≈ 2–3× the point spacing along a scanline.
        extrapolate: fill the rows above the top and below the bottom scanline.
        smooth: 5×5 median on the filled map (removes single-pixel outliers from the fills).
        min_depth_m: lower clip for the floor extrapolation.

    Returns:
        ``(H, W)`` float32 metres, 0 where nothing could be filled.
    """
    d = _check(depth_m)
    kh = 2 * math.ceil(beam_gap / 2.0) + 1
    kw = max(1, int(width_px) | 1)
    inv = _invert(d)
    inv = cv2.dilate(inv, np.ones((kh, kw), np.uint8))
    inv = cv2.morphologyEx(inv, cv2.MORPH_CLOSE, np.ones((kh, kw + 2), np.uint8))
    inv = _fill_empty(inv, np.ones((kh + 4, 2 * kw + 3), np.uint8))
    if smooth:
        inv = cv2.medianBlur(inv, 5)
    occ = _occupied_rows(d) if extrapolate else None
    if occ is not None and occ.size:
        inv = _extend_top(inv, int(occ[0]) + kh + int(2 * beam_gap))
    out = _reinvert(inv)
    if occ is not None:
        out = _fill_remaining(_extend_bottom_inverse_linear(out, d, min_depth_m, beam_gap, occ))
    return out


def complete_depth_guided(
    depth_m: np.ndarray,
    guide: np.ndarray | None = None,
    *,
    beam_gap: float = 10.0,
    edge_gap_m: float = 0.3,
    edge_rel: float = 0.1,
    min_depth_m: float = 0.5,
) -> np.ndarray:
    """Scanline interpolation with thermal guidance at depth edges (module docstring).

    Args:
        depth_m: ``(H, W)`` float32 metres, 0 = no return.
        guide: ``(H, W)`` thermal frame (any dtype, raw counts or AGC) co-registered with the
            depth, or None (edges split at the midpoint between samples).
        beam_gap: scanline spacing in pixels; gaps longer than 2.5× this are not bridged.
        edge_gap_m, edge_rel: two samples are on different surfaces when their depths differ by
            more than ``max(edge_gap_m, edge_rel · nearer)``.
        min_depth_m: lower clip of the floor extrapolation.

    Returns:
        ``(H, W)`` float32 metres, 0 where nothing could be filled.
    """
    d = _check(depth_m)
    H, W = d.shape
    if guide is not None and np.shape(guide) != (H, W):
        raise ValueError(f"guided completion: guide shape {np.shape(guide)} != depth {d.shape}")
    # Close single-pixel gaps along the scanlines first (nearest wins), so every column sees them.
    d = _reinvert(_fill_empty(_invert(d), np.ones((1, 3), np.uint8)))
    valid = d > 0
    rows = np.arange(H, dtype=np.int16)[:, None]
    up = np.maximum.accumulate(np.where(valid, rows, np.int16(-1)), axis=0)
    dn = np.minimum.accumulate(np.where(valid, rows, np.int16(H))[::-1], axis=0)[::-1]
    ok = (up >= 0) & (dn < H) & ((dn - up) <= 2.5 * beam_gap)
    col_of = np.arange(W, dtype=np.intp)[None, :]

    def at_row(a: np.ndarray, r: np.ndarray) -> np.ndarray:
        # a[r[i, j], j] through a flat take: several times faster than 2-D fancy indexing.
        return np.take(a.reshape(-1), np.clip(r, 0, H - 1).astype(np.intp) * W + col_of)

    du, dd = at_row(d, up), at_row(d, dn)
    w = (rows - up).astype(np.float32) / np.maximum(dn - up, 1).astype(np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        lin = np.float32(1.0) / ((1 - w) / du + w / dd)
    jump = np.abs(du - dd) > np.maximum(edge_gap_m, edge_rel * np.minimum(du, dd))
    # A large jump is still one smooth surface when the next sample beyond either end continues
    # the same line in inverse depth (a floor: 1/Z is linear in the row, and adjacent scanlines
    # can differ by 40 % in depth there).
    up2 = at_row(up, up - 1)
    dn2 = at_row(dn, dn + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        iu, idn = 1.0 / du, 1.0 / dd
        iu2 = 1.0 / at_row(d, up2)
        id2 = 1.0 / at_row(d, dn2)
        slope = (idn - iu) / np.maximum(dn - up, 1)
        tol = 0.2 * np.abs(idn - iu) + 0.002
        above_ok = (up2 >= 0) & (np.abs(iu2 - (iu - slope * (up - up2))) < tol)
        below_ok = (dn2 < H) & (np.abs(id2 - (idn + slope * (dn2 - dn))) < tol)
    edge = jump & ~(above_ok | below_ok)
    if guide is None:
        pick_up = w < 0.5
    else:
        g = cv2.blur(np.asarray(guide, dtype=np.float32), (3, 3))
        diff_u = np.abs(g - at_row(g, up))
        diff_d = np.abs(g - at_row(g, dn))
        pick_up = np.where(diff_u != diff_d, diff_u < diff_d, w < 0.5)
    out = np.where(edge, np.where(pick_up, du, dd), lin)
    out = np.where(ok | valid, out, np.float32(0.0)).astype(np.float32)
    out = _reinvert(_extend_top(_invert(out)))
    out = _extend_bottom_inverse_linear(out, d, min_depth_m, beam_gap)
    if not out.all():
        # Wide holes (no return over several scanlines, image sides): the morphological result.
        out = np.where(out > 0, out, complete_depth(depth_m, beam_gap=beam_gap))
    return out

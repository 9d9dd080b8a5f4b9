"""Thermal person proposals: warm, person-shaped blobs of one frame, with their LiDAR depth.

The proposal stage of long-term tracking (issue 17): re-detection verifies the best of these with
the network when the tracker has lost its target, the distractor memory keeps the ones that are
not the target, and ``--init nearest|center|largest`` starts a tracker on one of them instead of a
hand-drawn box. One 256 × 192 frame costs about an eighth of the shipped TIR-D's network step
(measured interleaved with it, on a heavily loaded 2-core machine); everything is vectorised numpy
and OpenCV.

1. **Robust threshold with hysteresis.** People are warmer than most of an indoor scene, but the
   scene's level and spread change with the camera (raw counts, °C, 8-bit AGC): the background is
   the frame's median and its spread ``1.4826 · MAD`` (a standard deviation that a few warm
   objects do not inflate). A blob is the connected set of pixels above ``median + k_low ·
   spread`` (clothing) that holds pixels above ``median + k_sigma · spread`` (skin: the head, the
   hands). A floor on the spread (a thousandth of the 1–99 % range) keeps a flat, noiseless frame
   from making every pixel warm.
2. **Blobs.** An opening (3 × 3 cross) removes lone noise pixels; a closing joins a body split by
   cooler clothing; connected components (``cv2.connectedComponentsWithStats``) give boxes, pixel
   counts and (by ``np.bincount``) mean levels. Fragments of one body (head above torso, torso
   above legs) are merged when their columns overlap and, where depth exists, their depths agree.
   A blob's box is the extent of its pixels above half its mean contrast (so the fringe of noise
   pixels the low threshold lets in does not widen a hot body's box).
3. **Person-likeness.** Kept: boxes of at least ``min_height_px``, height/width in [0.6, 6], filled
   at least a quarter. Scored by contrast ``tanh(z / (2 k))`` (``z`` = the blob's mean level in
   background spreads), by aspect (a standing person is about 2.5 times as tall as wide; log-normal
   weight) and, with depth, by metric height: ``h_px · depth / fy`` near 1.6 m (sitting, partly
   hidden and tall people stay plausible; a 30 cm radiator or a 4 m wall does not).
4. **Depth.** A blob's depth is the median LiDAR return on its own warm pixels (the body, never the
   wall behind it) plus 0.1 m to the body centre, as :func:`tirdtrack.track.localize.localize`
   reports; NaN without depth, a camera, or a return on the blob. Its box is then grown over the
   returns at that depth below and beside it (a warm head above clothing as cool as the room:
   the LiDAR sees the whole body at one range), and aspect and metric height are scored on the
   grown box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from tirdtrack.core.camera import PinholeCamera

__all__ = ["INIT_MODES", "Proposal", "choose_proposal", "thermal_proposals"]

#: the ways ``choose_proposal`` picks a person to follow when no box is given
INIT_MODES = ("nearest", "center", "largest")

#: a standing or walking person's box is about 2.5 times as tall as wide (sim and VOT-TIR)
_ASPECT = 2.5
_ASPECT_SIGMA = 0.7  # in log units: 1.25 (sitting) and 5 (side view, arms in) still score ~0.6
_HEIGHT_M = 1.6
_HEIGHT_SIGMA = 0.4  # in log units: 1.0 m (sitting, legs hidden) scores ~0.6, 0.3 m ~0
#: the LiDAR sees the body's front; the tracker follows body centres (``localize``'s default)
_BODY_HALF_DEPTH_M = 0.10


@dataclass(frozen=True)
class Proposal:
    """One warm, person-shaped blob.

    Attributes:
        box_xywh: ``(4,)`` float64 pixels.
        score: person-likeness in ``[0, 1]`` (contrast × aspect × metric height).
        depth_m: body-centre depth (m) from the LiDAR returns in the box; NaN without depth.
        contrast: the blob's mean level above the background, in robust spreads.
    """

    box_xywh: np.ndarray
    score: float
    depth_m: float = math.nan
    contrast: float = 0.0

    @property
    def center(self) -> np.ndarray:
        x, y, w, h = self.box_xywh
        return np.array([x + w / 2, y + h / 2])


def _grey(tir: np.ndarray) -> np.ndarray:
    img = np.asarray(tir)
    if img.ndim == 3:  # AGC video stored as three equal channels
        img = img[..., 0]
    if img.ndim != 2:
        raise ValueError(f"proposals: thermal frame must be (H, W) or (H, W, 3), got {img.shape}")
    return img.astype(np.float32)


def _merge_fragments(boxes: np.ndarray, depth: np.ndarray, max_gap_px: float) -> np.ndarray:
    """Union-find over boxes whose columns overlap by half the narrower one, vertically within
    ``max_gap_px``, and whose depths (where both exist) agree within 0.6 m; ``(n,)`` group ids."""
    n = len(boxes)
    x0, y0 = boxes[:, 0], boxes[:, 1]
    x1, y1 = x0 + boxes[:, 2], y0 + boxes[:, 3]
    ox = np.minimum(x1[:, None], x1[None]) - np.maximum(x0[:, None], x0[None])
    narrow = np.minimum(boxes[:, 2][:, None], boxes[:, 2][None])
    gap = np.maximum(y0[:, None], y0[None]) - np.minimum(y1[:, None], y1[None])
    dd = np.abs(depth[:, None] - depth[None])
    same_depth = ~(dd > 0.6)  # NaN (no depth on one side) does not veto
    link = (ox >= 0.5 * narrow) & (gap <= max_gap_px) & same_depth
    group = np.arange(n)
    for i, j in zip(*np.nonzero(np.triu(link, 1)), strict=True):
        gi, gj = group[i], group[j]
        if gi != gj:
            group[group == gj] = gi
    return group


def thermal_proposals(
    tir: np.ndarray,
    depth_m: np.ndarray | None = None,
    camera: PinholeCamera | None = None,
    *,
    k_sigma: float = 3.0,
    k_low: float = 1.5,
    min_height_px: float = 8.0,
    max_proposals: int = 8,
    blur_px: float = 1.0,
) -> list[Proposal]:
    """Warm person-shaped blobs of one thermal frame, best first (see the module text).

    Args:
        tir: ``(H, W)`` thermal frame (raw counts, °C or 8-bit AGC; ``(H, W, 3)`` AGC accepted).
        depth_m: ``(H, W)`` float32 metres co-registered with ``tir``, 0 = no return; optional.
        camera: the thermal camera (``fy`` turns pixel heights into metres); needed with depth.
        k_sigma: a blob needs pixels this many robust spreads above the median (skin).
        k_low: and spans the connected pixels at least this many spreads above it (clothing);
            ``k_low = k_sigma`` is a single threshold.
        min_height_px: smaller blobs are noise or far away (at least 4 % of the frame height
            is required in any case: 8 px at 192 rows, 19 at 480).
        max_proposals: at most this many are returned (and localised in depth).
        blur_px: Gaussian sigma before thresholding (sensor noise); 0 = none.

    Returns:
        ``Proposal`` list sorted by descending score (may be empty).
    """
    img = _grey(tir)
    full_h, full_w = img.shape
    # large frames (640 x 480) are read at half size: the cost is in the per-pixel passes, and
    # halving a 256 x 192 frame lost a tenth of its proposals on the val suite
    scale = max(1, max(full_h, full_w) // 320)
    dm = None if depth_m is None else np.asarray(depth_m, dtype=np.float32)
    if scale > 1:
        img = cv2.resize(img, (full_w // scale, full_h // scale), interpolation=cv2.INTER_AREA)
        if dm is not None:  # nearest: never blend a body's depth with the wall's
            dm = dm[: full_h // scale * scale : scale, : full_w // scale * scale : scale]
    height, width = img.shape
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), float(blur_px) / scale)
    sample = img[::2, ::2]
    med = float(np.median(sample))
    spread = 1.4826 * float(np.median(np.abs(sample - med)))
    lo, hi = np.percentile(sample, (1.0, 99.0))
    spread = max(spread, 1e-3 * float(hi - lo), 1e-6)
    binary = (img > med + k_low * spread).astype(np.uint8)
    # opening with a 3 x 3 cross drops lone noise pixels (and those glued to a body's edge) but
    # keeps the bounding box of anything three pixels wide; the closing then joins a body split
    # by cooler clothing
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, cross)
    k = max(3, (min(height, width) // 64) | 1)
    binary = cv2.morphologyEx(binary, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    if n <= 1:
        return []
    st = stats[1:].astype(np.float64)
    # hysteresis: a component counts only if it holds a hot seed (skin: head, hands)
    hot = np.bincount(labels.ravel(), weights=(img > med + k_sigma * spread).ravel(), minlength=n)
    keep = (st[:, 4] >= 4) & (hot[1:] >= 2)
    if not keep.any():
        return []
    sums = np.bincount(labels.ravel(), weights=img.ravel(), minlength=n)[1:]
    idx = np.flatnonzero(keep)
    boxes = st[idx, :4]
    pixels = st[idx, 4]
    level = sums[idx] / pixels
    with_depth = depth_m is not None and camera is not None
    # the depth of a blob is the median LiDAR return on its warm pixels: those are the body
    # itself, never the wall behind it (which a box-based estimate must reason away)
    lab = labels.ravel()
    dv = dm.ravel() if with_depth and dm is not None else None
    frag_depth = _label_medians(lab, dv, idx + 1) if dv is not None else np.full(len(idx), np.nan)
    group = _merge_fragments(boxes, frag_depth, max_gap_px=max(2.0, 0.02 * height))
    gids, inv = np.unique(group, return_inverse=True)
    gx0 = np.full(len(gids), np.inf)
    gy0 = np.full(len(gids), np.inf)
    gx1 = np.full(len(gids), -np.inf)
    gy1 = np.full(len(gids), -np.inf)
    np.minimum.at(gx0, inv, boxes[:, 0])
    np.minimum.at(gy0, inv, boxes[:, 1])
    np.maximum.at(gx1, inv, boxes[:, 0] + boxes[:, 2])
    np.maximum.at(gy1, inv, boxes[:, 1] + boxes[:, 3])
    gpix = np.bincount(inv, weights=pixels)
    glevel = np.bincount(inv, weights=level * pixels) / gpix
    to_group = np.zeros(n, np.int64)  # component label -> group + 1 (0 = dropped)
    to_group[idx + 1] = inv + 1
    pix_group = to_group[lab]
    gdepth = np.full(len(gids), np.nan)
    if dv is not None:
        gdepth = _label_medians(pix_group, dv, np.arange(1, len(gids) + 1))
    # the box is the extent of the pixels above half the blob's mean contrast: the low
    # threshold's noise fringe (and the closing's) would otherwise widen a hot body's box
    pix = np.flatnonzero(pix_group)
    g = pix_group[pix] - 1
    above = img.ravel()[pix] > med + 0.5 * (glevel[g] - med)
    pix, g = pix[above], g[above]
    if len(pix):
        py, px = np.divmod(pix, width)
        tx0 = np.full(len(gids), np.inf)
        ty0 = np.full(len(gids), np.inf)
        tx1 = np.full(len(gids), -np.inf)
        ty1 = np.full(len(gids), -np.inf)
        np.minimum.at(tx0, g, px)
        np.minimum.at(ty0, g, py)
        np.maximum.at(tx1, g, px + 1)
        np.maximum.at(ty1, g, py + 1)
        has = np.isfinite(tx0)
        gx0, gy0 = np.where(has, tx0, gx0), np.where(has, ty0, gy0)
        gx1, gy1 = np.where(has, tx1, gx1), np.where(has, ty1, gy1)
    gw, gh = gx1 - gx0, gy1 - gy0
    aspect = gh / np.maximum(gw, 1.0)
    fill = gpix / np.maximum(gw * gh, 1.0)
    ok = (
        (gh * scale >= max(min_height_px, 0.04 * full_h))
        & (aspect >= 0.6)
        & (aspect <= 6.0)
        & (fill >= 0.25)
        & (gw <= 0.6 * width)
        & (gh <= 0.98 * height)
    )
    if not ok.any():
        return []
    z = (glevel[ok] - med) / spread
    cand = np.c_[gx0[ok], gy0[ok], gw[ok], gh[ok]] * scale
    score = np.tanh(z / (2.0 * k_low)) * np.exp(
        -0.5 * ((np.log(aspect[ok]) - math.log(_ASPECT)) / _ASPECT_SIGMA) ** 2
    )
    depth = gdepth[ok] + _BODY_HALF_DEPTH_M
    if with_depth:
        assert camera is not None and depth_m is not None
        cand = _grow_by_depth(cand, depth, np.asarray(depth_m, np.float32), camera.fy)
        aspect_ok = cand[:, 3] / np.maximum(cand[:, 2], 1.0)
        score = np.tanh(z / (2.0 * k_low)) * np.exp(
            -0.5 * ((np.log(aspect_ok) - math.log(_ASPECT)) / _ASPECT_SIGMA) ** 2
        )
        tall_m = cand[:, 3] * depth / camera.fy
        plaus = np.exp(-0.5 * (np.log(tall_m / _HEIGHT_M) / _HEIGHT_SIGMA) ** 2)
        score = score * np.where(np.isfinite(depth), plaus, 1.0)
    order = np.argsort(-score, kind="stable")[:max_proposals]
    return [Proposal(cand[i].copy(), float(score[i]), float(depth[i]), float(z[i])) for i in order]


def _grow_by_depth(
    boxes: np.ndarray, depth_body: np.ndarray, depth_m: np.ndarray, fy: float
) -> np.ndarray:
    """Extend each blob's box over the LiDAR returns at its depth below and beside it.

    Clothing is often no warmer than the room, so a blob may be only a head or a torso; the
    LiDAR sees the whole body at one range. Returns within 0.3 m of the blob's surface, in the
    columns of the box widened by its width on each side and in the rows from its top down
    to a 2.1 m tall person's feet, give the body's extent (never smaller than the blob); when
    they span the whole widened band they are a wall or a floor, and the box stays.
    """
    out = boxes.copy()
    height, width = depth_m.shape
    for i, (x, y, w, h) in enumerate(boxes):
        d = depth_body[i]
        if not math.isfinite(d) or d <= 0:
            continue
        x0 = int(max(0, math.floor(x - w)))
        x1 = int(min(width, math.ceil(x + 2 * w)))
        y0 = int(max(0, math.floor(y)))
        y1 = int(min(height, math.ceil(y + 2.1 * fy / d)))
        sub = depth_m[y0:y1, x0:x1]
        near = (sub > 0) & (np.abs(sub - (d - _BODY_HALF_DEPTH_M)) <= 0.3)
        rows, cols = np.nonzero(near)
        # returns at that depth across the whole widened band are a wall or a floor the blob
        # sits on (a radiator), not a body standing in front of its background
        if not len(rows) or (cols.min() == 0 and cols.max() == sub.shape[1] - 1):
            continue
        nx0, nx1 = min(x, x0 + cols.min()), max(x + w, x0 + cols.max() + 1)
        ny1 = max(y + h, y0 + rows.max() + 1)
        out[i] = [nx0, y, nx1 - nx0, ny1 - y]
    return out


def _label_medians(labels: np.ndarray, depth: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Median of the valid (``> 0``) ``depth`` values of each label in ``ids`` (NaN if none);
    one sort of the ``(label, depth)`` pairs, no loop over labels."""
    out = np.full(len(ids), np.nan)
    sel = (depth > 0) & np.isin(labels, ids)
    if not sel.any():
        return out
    lab_s, d_s = labels[sel], depth[sel]
    order = np.lexsort((d_s, lab_s))
    lab_s, d_s = lab_s[order], d_s[order]
    uniq, start, count = np.unique(lab_s, return_index=True, return_counts=True)
    out[np.searchsorted(ids, uniq)] = d_s[start + count // 2]
    return out


def choose_proposal(
    proposals: Sequence[Proposal],
    mode: str,
    image_size: tuple[int, int],
    min_score: float = 0.2,
) -> Proposal | None:
    """The proposal a robot told "follow me" starts on; ``None`` when nobody is in view.

    ``nearest``: the smallest depth (proposals without depth rank behind those with it, by box
    height: the nearer of two people looks taller); ``center``: the box centre nearest the image
    centre; ``largest``: the largest box area. Only proposals scoring at least ``min_score``
    compete (all of them when none does).
    """
    if mode not in INIT_MODES:
        raise ValueError(f"init mode must be one of {', '.join(INIT_MODES)}, got {mode!r}")
    if not proposals:
        return None
    pool = [p for p in proposals if p.score >= min_score] or list(proposals)
    if mode == "nearest":

        def key(p: Proposal) -> tuple[float, float]:
            return (p.depth_m if math.isfinite(p.depth_m) else math.inf, -float(p.box_xywh[3]))

        return min(pool, key=key)
    if mode == "center":
        c = np.array(image_size, dtype=np.float64) / 2
        return min(pool, key=lambda p: float(np.hypot(*(p.center - c))))
    return max(pool, key=lambda p: float(p.box_xywh[2] * p.box_xywh[3]))

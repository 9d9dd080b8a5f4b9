"""Per-frame overlap (IoU) and centre-error kernels, one per toolkit convention.

Benchmarks disagree on how an IoU is computed, and the difference shows in the third decimal:

* ``continuous`` — boxes are real-valued rectangles (pixel ``i`` covers ``[i, i+1)``), no clipping.
  This is what got10k's ``ExperimentOTB`` uses (``rect_iou`` without bounds).
* ``got10k_bounded`` — got10k's ``rect_iou(..., bound=(W, H))`` as used by ``ExperimentGOT10k``:
  ``x`` is clamped to ``[0, W]`` and *then* ``w`` to ``[0, W - x]``. A box hanging off the left
  edge therefore keeps its full width after clamping (it is shifted, not cut); we reproduce that
  quirk on purpose so that AO/SR equal the toolkit's numbers.
* ``vot_raster`` — vot-toolkit's ``calculate_overlap``: both regions are rounded to integer
  pixels, rasterised inside the image, and pixels are counted. Its special cases (two empty
  regions overlap 1; a union bounding box one pixel thin overlaps 1; a raster window one pixel
  thin overlaps 0) are reproduced in closed form without rasterising.

All kernels are vectorised over a leading frame axis: ``(N, 4)`` ``x, y, w, h`` float64 boxes in,
``(N,)`` float64 out.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "IOU_KINDS",
    "center_error",
    "frame_iou",
    "iou_continuous",
    "iou_got10k_bounded",
    "iou_vot_raster",
    "normalized_center_error",
]

IOU_KINDS = ("continuous", "got10k_bounded", "vot_raster")

# got10k adds machine epsilon to the union before dividing (metrics.py); kept for exact parity.
_EPS = np.finfo(float).eps


def _as_boxes(b: np.ndarray) -> np.ndarray:
    arr = np.asarray(b, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"boxes must have shape (N, 4), got {arr.shape}")
    return arr


def _rect_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    x1 = np.maximum(a[:, 0], b[:, 0])
    y1 = np.maximum(a[:, 1], b[:, 1])
    x2 = np.minimum(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2])
    y2 = np.minimum(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3])
    inter = np.maximum(x2 - x1, 0.0) * np.maximum(y2 - y1, 0.0)
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    with np.errstate(invalid="ignore"):
        return np.clip(inter / (union + _EPS), 0.0, 1.0)


def iou_continuous(pred_xywh: np.ndarray, gt_xywh: np.ndarray) -> np.ndarray:
    """Continuous IoU of ``(N, 4)`` boxes, no clipping; NaN in either box gives NaN."""
    return _rect_iou(_as_boxes(pred_xywh), _as_boxes(gt_xywh))


def _got10k_bound(b: np.ndarray, width: float, height: float) -> np.ndarray:
    out = b.copy()
    out[:, 0] = np.clip(b[:, 0], 0.0, width)
    out[:, 1] = np.clip(b[:, 1], 0.0, height)
    out[:, 2] = np.clip(b[:, 2], 0.0, width - out[:, 0])
    out[:, 3] = np.clip(b[:, 3], 0.0, height - out[:, 1])
    return out


def iou_got10k_bounded(
    pred_xywh: np.ndarray, gt_xywh: np.ndarray, width: float, height: float
) -> np.ndarray:
    """IoU after got10k's image bounding (see module docstring); ``(N,)`` float64."""
    a = _got10k_bound(_as_boxes(pred_xywh), width, height)
    b = _got10k_bound(_as_boxes(gt_xywh), width, height)
    return _rect_iou(a, b)


def _raster_extent(
    box: np.ndarray, empty: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rounded integer origin/size and inclusive bounds; empty regions get bounds (0,0,0,0)."""
    r = np.round(np.where(empty[:, None], 0.0, box))
    x, y, w, h = r[:, 0], r[:, 1], r[:, 2], r[:, 3]
    left = np.where(empty, 0.0, x)
    top = np.where(empty, 0.0, y)
    right = np.where(empty, 0.0, x + w - 1)
    bottom = np.where(empty, 0.0, y + h - 1)
    return x, y, w, h, np.stack([left, top, right, bottom], axis=1), r


def iou_vot_raster(
    pred_xywh: np.ndarray,
    gt_xywh: np.ndarray,
    width: int,
    height: int,
    pred_empty: np.ndarray | None = None,
    gt_empty: np.ndarray | None = None,
) -> np.ndarray:
    """vot-toolkit's bounded raster overlap, ``(N,)`` float64.

    Args:
        pred_xywh, gt_xywh: ``(N, 4)`` boxes in pixels; rows with a NaN are empty regions.
        width, height: image size in pixels (the raster window is ``[0, W-1] × [0, H-1]``).
        pred_empty, gt_empty: optional ``(N,)`` bool, extra rows to treat as empty regions
            (VOT's ``Special`` region, e.g. the initialisation frame).
    """
    p = _as_boxes(pred_xywh)
    g = _as_boxes(gt_xywh)
    pe = ~np.all(np.isfinite(p), axis=1)
    ge = ~np.all(np.isfinite(g), axis=1)
    if pred_empty is not None:
        pe |= np.asarray(pred_empty, dtype=bool)
    if gt_empty is not None:
        ge |= np.asarray(gt_empty, dtype=bool)
    px, py, pw, ph, pb, _ = _raster_extent(p, pe)
    gx, gy, gw, gh, gb, _ = _raster_extent(g, ge)

    union = np.stack(
        [
            np.minimum(pb[:, 0], gb[:, 0]),
            np.minimum(pb[:, 1], gb[:, 1]),
            np.maximum(pb[:, 2], gb[:, 2]),
            np.maximum(pb[:, 3], gb[:, 3]),
        ],
        axis=1,
    )
    # VOT: a union box with no extent on either axis counts as "both empty" → overlap 1.
    degenerate_union = (union[:, 0] >= union[:, 2]) | (union[:, 1] >= union[:, 3])
    # the raster window: the union box cut to the image; a window one pixel thin on either axis
    # is "outside" for VOT (overlap 0), even if both regions have pixels there
    rb0 = np.maximum(0.0, union[:, 0])
    rb1 = np.maximum(0.0, union[:, 1])
    rb2 = np.minimum(width - 1.0, union[:, 2])
    rb3 = np.minimum(height - 1.0, union[:, 3])
    outside = (rb0 >= rb2) | (rb1 >= rb3)

    def pixels(x, y, w, h, empty):  # inclusive pixel spans inside the raster window
        hidden = empty | (x > rb2) | (x + w - 1 < rb0) | (y > rb3) | (y + h - 1 < rb1)
        c0, c1 = np.maximum(x, rb0), np.minimum(x + w - 1, rb2)
        r0, r1 = np.maximum(y, rb1), np.minimum(y + h - 1, rb3)
        c0 = np.where(hidden, 0.0, c0)
        c1 = np.where(hidden, -1.0, c1)
        return c0, c1, r0, np.where(hidden, -1.0, r1)

    pc0, pc1, pr0, pr1 = pixels(px, py, pw, ph, pe)
    gc0, gc1, gr0, gr1 = pixels(gx, gy, gw, gh, ge)
    area_p = np.maximum(pc1 - pc0 + 1, 0.0) * np.maximum(pr1 - pr0 + 1, 0.0)
    area_g = np.maximum(gc1 - gc0 + 1, 0.0) * np.maximum(gr1 - gr0 + 1, 0.0)
    ix = np.maximum(np.minimum(pc1, gc1) - np.maximum(pc0, gc0) + 1, 0.0)
    iy = np.maximum(np.minimum(pr1, gr1) - np.maximum(pr0, gr0) + 1, 0.0)
    inter = ix * iy
    uni = area_p + area_g - inter
    iou = np.where(uni > 0, inter / np.where(uni > 0, uni, 1.0), 0.0)
    # order matters: VOT tests the degenerate union first, then the window, then counts pixels
    iou = np.where(outside, 0.0, iou)
    return np.where(degenerate_union, 1.0, iou)


def frame_iou(
    kind: str,
    pred_xywh: np.ndarray,
    gt_xywh: np.ndarray,
    width: float,
    height: float,
) -> np.ndarray:
    """Dispatch on ``kind`` (one of :data:`IOU_KINDS`); ``(N,)`` float64.

    For ``continuous`` and ``got10k_bounded`` a NaN box gives NaN (the caller decides how absent
    frames count); ``vot_raster`` treats NaN boxes as empty regions, as VOT does.
    """
    if kind == "continuous":
        return iou_continuous(pred_xywh, gt_xywh)
    if kind == "got10k_bounded":
        return iou_got10k_bounded(pred_xywh, gt_xywh, width, height)
    if kind == "vot_raster":
        return iou_vot_raster(pred_xywh, gt_xywh, int(width), int(height))
    raise ValueError(f"unknown IoU kind {kind!r}; expected one of {IOU_KINDS}")


def center_error(pred_xywh: np.ndarray, gt_xywh: np.ndarray) -> np.ndarray:
    """Euclidean distance between box centres in pixels, ``(N,)``.

    The centre is ``x + w/2``; got10k's and pytracking's ``x + (w-1)/2`` gives the same distance,
    since the half-pixel shift cancels between the two boxes.
    """
    p = _as_boxes(pred_xywh)
    g = _as_boxes(gt_xywh)
    d = (p[:, :2] + 0.5 * p[:, 2:]) - (g[:, :2] + 0.5 * g[:, 2:])
    return np.hypot(d[:, 0], d[:, 1])


def normalized_center_error(pred_xywh: np.ndarray, gt_xywh: np.ndarray) -> np.ndarray:
    """LaSOT's normalised centre error: the centre offset divided by the GT ``(w, h)``, ``(N,)``."""
    p = _as_boxes(pred_xywh)
    g = _as_boxes(gt_xywh)
    d = (p[:, :2] + 0.5 * p[:, 2:]) - (g[:, :2] + 0.5 * g[:, 2:])
    with np.errstate(divide="ignore", invalid="ignore"):
        d = d / g[:, 2:]
    return np.hypot(d[:, 0], d[:, 1])

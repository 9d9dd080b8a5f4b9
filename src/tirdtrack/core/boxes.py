"""Box formats, conversions, IoU and GIoU for numpy and torch.

Convention (design.md): the canonical box is ``x, y, w, h`` in pixels, 0-based, continuous
coordinates (pixel ``i`` covers ``[i, i+1)``), so ``x2 = x + w`` with no ``-1``. An absent target
is ``nan, nan, nan, nan``. Every other format lives only in functions that say so in their name.

All functions accept arrays of shape ``(..., 4)`` and broadcast over the leading axes.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import torch

__all__ = [
    "BoxMode",
    "box_area",
    "box_giou",
    "box_iou",
    "box_iou_pairwise",
    "clip_box_xywh",
    "convert_box",
    "cxcywh_to_xywh",
    "cxcywh_to_xyxy",
    "denormalize_box",
    "is_valid_box_xywh",
    "normalize_box",
    "torch_box_giou",
    "torch_box_iou",
    "torch_cxcywh_to_xyxy",
    "torch_xyxy_to_cxcywh",
    "xywh_to_cxcywh",
    "xywh_to_xyxy",
    "xyxy_to_cxcywh",
    "xyxy_to_xywh",
]


class BoxMode(StrEnum):
    """Explicit box format tags (detectron2-style), used by :func:`convert_box`."""

    XYWH = "xywh"
    XYXY = "xyxy"
    CXCYWH = "cxcywh"


def _split(b: Any) -> tuple[Any, Any, Any, Any]:
    return b[..., 0], b[..., 1], b[..., 2], b[..., 3]


def _stack(a: Any, b: Any, c: Any, d: Any) -> Any:
    # Works for numpy and torch alike: both provide ``stack`` with ``axis``/``dim`` as -1.
    if isinstance(a, np.ndarray) or np.isscalar(a):
        return np.stack([a, b, c, d], axis=-1)
    import torch

    return torch.stack([a, b, c, d], dim=-1)


def xywh_to_xyxy(box_xywh: Any) -> Any:
    """``(x, y, w, h)`` → ``(x1, y1, x2, y2)`` with ``x2 = x + w`` (continuous coordinates)."""
    x, y, w, h = _split(_as_array(box_xywh))
    return _stack(x, y, x + w, y + h)


def xyxy_to_xywh(box_xyxy: Any) -> Any:
    """``(x1, y1, x2, y2)`` → ``(x, y, w, h)``."""
    x1, y1, x2, y2 = _split(_as_array(box_xyxy))
    return _stack(x1, y1, x2 - x1, y2 - y1)


def xywh_to_cxcywh(box_xywh: Any) -> Any:
    """``(x, y, w, h)`` → centre format ``(cx, cy, w, h)``."""
    x, y, w, h = _split(_as_array(box_xywh))
    return _stack(x + 0.5 * w, y + 0.5 * h, w, h)


def cxcywh_to_xywh(box_cxcywh: Any) -> Any:
    """Centre format ``(cx, cy, w, h)`` → ``(x, y, w, h)``."""
    cx, cy, w, h = _split(_as_array(box_cxcywh))
    return _stack(cx - 0.5 * w, cy - 0.5 * h, w, h)


def xyxy_to_cxcywh(box_xyxy: Any) -> Any:
    """``(x1, y1, x2, y2)`` → ``(cx, cy, w, h)``."""
    return xywh_to_cxcywh(xyxy_to_xywh(box_xyxy))


def cxcywh_to_xyxy(box_cxcywh: Any) -> Any:
    """``(cx, cy, w, h)`` → ``(x1, y1, x2, y2)``."""
    return xywh_to_xyxy(cxcywh_to_xywh(box_cxcywh))


_TO_XYWH = {BoxMode.XYWH: lambda b: b, BoxMode.XYXY: xyxy_to_xywh, BoxMode.CXCYWH: cxcywh_to_xywh}
_FROM_XYWH = {BoxMode.XYWH: lambda b: b, BoxMode.XYXY: xywh_to_xyxy, BoxMode.CXCYWH: xywh_to_cxcywh}


def convert_box(box: Any, src: BoxMode | str, dst: BoxMode | str) -> Any:
    """Convert between any two :class:`BoxMode` formats (pixel or normalised alike)."""
    return _FROM_XYWH[BoxMode(dst)](_TO_XYWH[BoxMode(src)](_as_array(box)))


def normalize_box(box: Any, width: float, height: float) -> Any:
    """Divide a box of any format by the image size: ``x, w`` by ``width``; ``y, h`` by ``height``.

    The result is the ``*_norm`` variant of the same format (e.g. ``box_cxcywh_norm``).
    """
    b = _as_array(box)
    a, c, d, e = _split(b)
    return _stack(a / width, c / height, d / width, e / height)


def denormalize_box(box_norm: Any, width: float, height: float) -> Any:
    """Inverse of :func:`normalize_box`."""
    b = _as_array(box_norm)
    a, c, d, e = _split(b)
    return _stack(a * width, c * height, d * width, e * height)


def _as_array(b: Any) -> Any:
    if isinstance(b, np.ndarray):
        return b.astype(np.float64, copy=False) if b.dtype.kind in "iub" else b
    try:
        import torch

        if isinstance(b, torch.Tensor):
            return b if b.is_floating_point() else b.float()
    except ImportError:  # pragma: no cover - torch is a hard dependency, but core stays importable
        pass
    return np.asarray(b, dtype=np.float64)


def is_valid_box_xywh(box_xywh: Any) -> np.ndarray:
    """True where the box is finite with ``w > 0`` and ``h > 0``; shape ``(...)``."""
    b = np.asarray(box_xywh, dtype=np.float64)
    return np.all(np.isfinite(b), axis=-1) & (b[..., 2] > 0) & (b[..., 3] > 0)


def clip_box_xywh(box_xywh: Any, width: float, height: float, min_size: float = 0.0) -> np.ndarray:
    """Clip a box to the image ``[0, width) × [0, height)``; keeps at least ``min_size`` px.

    A box entirely outside the image collapses onto the nearest border with size ``min_size``.
    NaN boxes stay NaN.
    """
    b = np.asarray(box_xywh, dtype=np.float64)
    x1 = np.clip(b[..., 0], 0.0, width - min_size)
    y1 = np.clip(b[..., 1], 0.0, height - min_size)
    x2 = np.clip(b[..., 0] + b[..., 2], x1 + min_size, width)
    y2 = np.clip(b[..., 1] + b[..., 3], y1 + min_size, height)
    return np.stack([x1, y1, x2 - x1, y2 - y1], axis=-1)


def box_area(box_xywh: Any) -> np.ndarray:
    """Area of ``xywh`` boxes; negative sizes count as zero."""
    b = np.asarray(box_xywh, dtype=np.float64)
    return np.maximum(b[..., 2], 0.0) * np.maximum(b[..., 3], 0.0)


def _iou_terms(a_xyxy: np.ndarray, b_xyxy: np.ndarray) -> tuple[np.ndarray, ...]:
    ix1 = np.maximum(a_xyxy[..., 0], b_xyxy[..., 0])
    iy1 = np.maximum(a_xyxy[..., 1], b_xyxy[..., 1])
    ix2 = np.minimum(a_xyxy[..., 2], b_xyxy[..., 2])
    iy2 = np.minimum(a_xyxy[..., 3], b_xyxy[..., 3])
    inter = np.maximum(ix2 - ix1, 0.0) * np.maximum(iy2 - iy1, 0.0)
    area_a = np.maximum(a_xyxy[..., 2] - a_xyxy[..., 0], 0.0) * np.maximum(
        a_xyxy[..., 3] - a_xyxy[..., 1], 0.0
    )
    area_b = np.maximum(b_xyxy[..., 2] - b_xyxy[..., 0], 0.0) * np.maximum(
        b_xyxy[..., 3] - b_xyxy[..., 1], 0.0
    )
    union = area_a + area_b - inter
    return inter, union


def box_iou(a_xywh: Any, b_xywh: Any) -> np.ndarray:
    """Element-wise IoU of ``xywh`` boxes with broadcasting; shape ``(...)``.

    Degenerate boxes (zero or negative size) have area 0; when the union is 0 the IoU is 0.
    Any NaN coordinate gives NaN, so callers decide how absent frames count (see ``eval/``).
    """
    a = xywh_to_xyxy(np.asarray(a_xywh, dtype=np.float64))
    b = xywh_to_xyxy(np.asarray(b_xywh, dtype=np.float64))
    inter, union = _iou_terms(a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    nan = np.isnan(a).any(axis=-1) | np.isnan(b).any(axis=-1)
    return np.where(nan, np.nan, iou)


def box_iou_pairwise(a_xywh: Any, b_xywh: Any) -> np.ndarray:
    """IoU matrix between ``(N, 4)`` and ``(M, 4)`` boxes; shape ``(N, M)``."""
    a = np.asarray(a_xywh, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b_xywh, dtype=np.float64).reshape(-1, 4)
    return box_iou(a[:, None, :], b[None, :, :])


def box_giou(a_xywh: Any, b_xywh: Any) -> np.ndarray:
    """Element-wise generalised IoU (Rezatofighi et al. 2019), in ``[-1, 1]``.

    ``GIoU = IoU - (|C| - |A ∪ B|) / |C|`` with ``C`` the smallest enclosing box. Two degenerate
    boxes with an empty enclosure give 0 (nothing to compare); NaN propagates.
    """
    a = xywh_to_xyxy(np.asarray(a_xywh, dtype=np.float64))
    b = xywh_to_xyxy(np.asarray(b_xywh, dtype=np.float64))
    inter, union = _iou_terms(a, b)
    cw = np.maximum(a[..., 2], b[..., 2]) - np.minimum(a[..., 0], b[..., 0])
    ch = np.maximum(a[..., 3], b[..., 3]) - np.minimum(a[..., 1], b[..., 1])
    enclose = np.maximum(cw, 0.0) * np.maximum(ch, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
        penalty = np.where(
            enclose > 0, (enclose - union) / np.where(enclose > 0, enclose, 1.0), 0.0
        )
    giou = iou - penalty
    nan = np.isnan(a).any(axis=-1) | np.isnan(b).any(axis=-1)
    return np.where(nan, np.nan, giou)


# --------------------------------------------------------------------------------------------
# torch versions (differentiable; used by the training objective). Boxes in ``xyxy`` because the
# corner head predicts corners; ``eps`` keeps gradients finite for degenerate predictions.


def torch_cxcywh_to_xyxy(box_cxcywh: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` centre boxes → corners."""
    return cxcywh_to_xyxy(box_cxcywh)


def torch_xyxy_to_cxcywh(box_xyxy: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` corners → centre boxes."""
    return xyxy_to_cxcywh(box_xyxy)


def _torch_terms(a: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, ...]:
    import torch

    ix1 = torch.maximum(a[..., 0], b[..., 0])
    iy1 = torch.maximum(a[..., 1], b[..., 1])
    ix2 = torch.minimum(a[..., 2], b[..., 2])
    iy2 = torch.minimum(a[..., 3], b[..., 3])
    inter = (ix2 - ix1).clamp(min=0) * (iy2 - iy1).clamp(min=0)
    area_a = (a[..., 2] - a[..., 0]).clamp(min=0) * (a[..., 3] - a[..., 1]).clamp(min=0)
    area_b = (b[..., 2] - b[..., 0]).clamp(min=0) * (b[..., 3] - b[..., 1]).clamp(min=0)
    return inter, area_a + area_b - inter


def torch_box_iou(a_xyxy: torch.Tensor, b_xyxy: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Element-wise IoU of ``xyxy`` tensors ``(..., 4)``."""
    inter, union = _torch_terms(a_xyxy, b_xyxy)
    return inter / (union + eps)


def torch_box_giou(a_xyxy: torch.Tensor, b_xyxy: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Element-wise GIoU of ``xyxy`` tensors ``(..., 4)``; the training loss uses ``1 - giou``."""
    import torch

    inter, union = _torch_terms(a_xyxy, b_xyxy)
    iou = inter / (union + eps)
    cw = torch.maximum(a_xyxy[..., 2], b_xyxy[..., 2]) - torch.minimum(
        a_xyxy[..., 0], b_xyxy[..., 0]
    )
    ch = torch.maximum(a_xyxy[..., 3], b_xyxy[..., 3]) - torch.minimum(
        a_xyxy[..., 1], b_xyxy[..., 1]
    )
    enclose = cw.clamp(min=0) * ch.clamp(min=0)
    return iou - (enclose - union) / (enclose + eps)

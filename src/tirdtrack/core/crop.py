"""Crop geometry shared by training and tracking (STARK ``sample_target``, stark.md §2.1–2.2).

A crop is a square of side ``ceil(sqrt(w·h)·factor)`` image pixels centred on the box centre,
zero-padded where it leaves the image and resized to ``output_size``. One :class:`CropParams`
describes it and is applied to every modality alike, so TIR, depth and RGB crops stay pixel-aligned:
thermal and RGB are resized bilinearly, depth by nearest neighbour so that no output pixel blends a
person's depth with the wall behind (a bilinear mix invents depths that exist nowhere in the scene).

Coordinates follow the project convention (pixel ``i`` covers ``[i, i + 1)``). In those continuous
coordinates ``cv2.resize`` is the pure scaling ``u_crop = (u_img − x1)·resize_factor``, so
:func:`box_to_crop` and :func:`box_from_crop` are exact inverses of each other and of the pixels.
Two STARK details differ on purpose, each by at most half a pixel: STARK's training target centres
the box at ``(size − 1)/2`` of the crop and its map-back uses the unrounded previous centre; here
both directions use the crop's actual (rounded) corner, so training targets and tracking map-back
agree with the pixels and with each other. The padding keeps STARK's off-by-one at the right and
bottom edge (the last image column/row is replaced by padding when the crop reaches it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from .modalities import MODALITY_SPECS, modality_spec

__all__ = [
    "CropParams",
    "box_from_crop",
    "box_to_crop",
    "clip_box_margin",
    "crop_image",
    "crop_mask",
    "crop_modalities",
    "crop_params",
    "jitter_box",
]

#: Modalities resized by nearest neighbour (values that must never be interpolated).
NEAREST_MODALITIES = frozenset(m for m, s in MODALITY_SPECS.items() if s.interpolation == "nearest")


@dataclass(frozen=True)
class CropParams:
    """Geometry of one square crop.

    Attributes:
        x1, y1: top-left corner of the crop window in image pixels (may be negative).
        crop_size: side of the window in image pixels (before resizing).
        output_size: side of the resized crop in pixels.
        center_x, center_y: the (unrounded) box centre the crop was built around.
    """

    x1: int
    y1: int
    crop_size: int
    output_size: int
    center_x: float
    center_y: float

    @property
    def resize_factor(self) -> float:
        """Output pixels per image pixel (STARK's ``resize_factor``)."""
        return self.output_size / self.crop_size

    def padding(self, width: int, height: int) -> tuple[int, int, int, int]:
        """``(left, top, right, bottom)`` pad widths in image pixels for a ``width×height`` image.

        Right/bottom use STARK's ``max(x2 − W + 1, 0)`` (see the module docstring).
        """
        x2 = self.x1 + self.crop_size
        y2 = self.y1 + self.crop_size
        left = max(0, -self.x1)
        top = max(0, -self.y1)
        right = max(x2 - width + 1, 0)
        bottom = max(y2 - height + 1, 0)
        return left, top, right, bottom


def _python_round(x: float) -> int:
    # STARK uses Python's round (banker's rounding: round(2.5) == 2); keep it for parity.
    return round(x)


def crop_params(
    box_xywh: np.ndarray | tuple[float, ...], factor: float, output_size: int
) -> CropParams:
    """Crop geometry around ``box_xywh`` (STARK ``sample_target`` steps 1–2).

    Args:
        box_xywh: ``(4,)`` x, y, w, h in image pixels (finite, w, h > 0).
        factor: crop side as a multiple of ``sqrt(w·h)`` (STARK: template 2.0, search 5.0).
        output_size: side of the resized crop in pixels.

    Raises:
        ValueError: a non-finite box or a crop side < 1 pixel.
    """
    x, y, w, h = (float(v) for v in np.asarray(box_xywh, dtype=np.float64).reshape(4))
    if not all(math.isfinite(v) for v in (x, y, w, h)) or w <= 0 or h <= 0:
        raise ValueError(f"crop_params: box must be finite with w, h > 0, got {[x, y, w, h]}")
    crop_size = math.ceil(math.sqrt(w * h) * factor)
    if crop_size < 1:
        raise ValueError(f"crop_params: crop side {crop_size} < 1 for box {[x, y, w, h]}")
    if output_size < 1:
        raise ValueError(f"crop_params: output_size must be >= 1, got {output_size}")
    cx, cy = x + 0.5 * w, y + 0.5 * h
    x1 = _python_round(cx - 0.5 * crop_size)
    y1 = _python_round(cy - 0.5 * crop_size)
    return CropParams(x1, y1, crop_size, int(output_size), cx, cy)


def _window(img: np.ndarray, params: CropParams, pad_value: float) -> np.ndarray:
    """The ``crop_size``² window of ``img``, padded with ``pad_value`` outside the image."""
    height, width = img.shape[:2]
    left, top, right, bottom = params.padding(width, height)
    x2 = params.x1 + params.crop_size
    y2 = params.y1 + params.crop_size
    ys, ye = params.y1 + top, y2 - bottom
    xs, xe = params.x1 + left, x2 - right
    out_shape = (params.crop_size, params.crop_size, *img.shape[2:])
    window = np.full(out_shape, pad_value, dtype=img.dtype)
    if ye > ys and xe > xs:
        window[top : top + (ye - ys), left : left + (xe - xs)] = img[ys:ye, xs:xe]
    return window


def crop_image(
    img: np.ndarray,
    params: CropParams,
    pad_value: float = 0.0,
    interpolation: str = "linear",
) -> np.ndarray:
    """Cut and resize one image with ``params``.

    Args:
        img: ``(H, W)`` or ``(H, W, C)`` array of any dtype cv2 resizes (uint8, uint16, float32).
        params: from :func:`crop_params`.
        pad_value: value outside the image (STARK: 0, black).
        interpolation: ``"linear"`` (TIR, RGB) or ``"nearest"`` (depth, masks, labels).

    Returns:
        ``(output_size, output_size[, C])`` array of ``img``'s dtype.
    """
    if interpolation not in ("linear", "nearest"):
        raise ValueError(f"crop_image: interpolation must be linear|nearest, got {interpolation!r}")
    window = _window(img, params, pad_value)
    if params.crop_size == params.output_size:
        return window
    # INTER_NEAREST samples floor(dst / scale) without the half-pixel offset INTER_LINEAR uses,
    # shifting depth against TIR by up to half an output pixel; NEAREST_EXACT uses pixel centres.
    flag = cv2.INTER_LINEAR if interpolation == "linear" else cv2.INTER_NEAREST_EXACT
    out = cv2.resize(window, (params.output_size, params.output_size), interpolation=flag)
    if window.ndim == 3 and out.ndim == 2:
        # cv2 drops a trailing singleton channel axis; keep the caller's layout.
        out = out[..., None]
    return out


def crop_mask(params: CropParams, width: int, height: int) -> np.ndarray:
    """``(output_size, output_size)`` bool padding mask, True = padded (no image content).

    As STARK: the full-resolution mask is resized bilinearly and any non-zero value counts as
    padded, a slight dilation of the padded border.
    """
    window = _window(np.zeros((height, width), np.float32), params, 1.0)
    if params.crop_size != params.output_size:
        size = (params.output_size, params.output_size)
        window = cv2.resize(window, size, interpolation=cv2.INTER_LINEAR)
    return window > 0.0


def crop_modalities(
    images: Mapping[str, np.ndarray | None],
    params: CropParams,
    pad_value: float | None = None,
) -> dict[str, np.ndarray]:
    """Crop every modality of one frame with the same geometry.

    Each modality is resized and padded as its ``core.modalities`` entry says (depth by nearest
    neighbour, the others bilinearly; all padded with 0) unless ``pad_value`` is given; ``None``
    entries (a modality the sequence lacks) are skipped.
    """
    out: dict[str, np.ndarray] = {}
    for modality, img in images.items():
        if img is None:
            continue
        spec = modality_spec(modality)
        pad = spec.pad_value if pad_value is None else pad_value
        out[modality] = crop_image(img, params, pad, spec.interpolation)
    return out


def box_to_crop(box_xywh: np.ndarray, params: CropParams) -> np.ndarray:
    """Image box(es) ``(..., 4)`` xywh → xywh in output-crop pixels (float64)."""
    b = np.asarray(box_xywh, dtype=np.float64)
    rf = params.resize_factor
    out = np.empty_like(b)
    out[..., 0] = (b[..., 0] - params.x1) * rf
    out[..., 1] = (b[..., 1] - params.y1) * rf
    out[..., 2:] = b[..., 2:] * rf
    return out


def box_from_crop(box_cxcywh_norm: np.ndarray, params: CropParams) -> np.ndarray:
    """Crop-normalised cx, cy, w, h (``(..., 4)``, the network output) → image xywh (float64)."""
    b = np.asarray(box_cxcywh_norm, dtype=np.float64)
    side = float(params.crop_size)  # normalised crop units → image pixels
    w = b[..., 2] * side
    h = b[..., 3] * side
    out = np.empty_like(b)
    out[..., 0] = params.x1 + b[..., 0] * side - 0.5 * w
    out[..., 1] = params.y1 + b[..., 1] * side - 0.5 * h
    out[..., 2] = w
    out[..., 3] = h
    return out


def clip_box_margin(
    box_xywh: np.ndarray, width: int, height: int, margin: float = 10.0
) -> np.ndarray:
    """STARK ``clip_box``: keep at least ``margin`` pixels of the box inside the image.

    ``x1 = min(max(0, x), W − m)``, ``x2 = min(max(m, x + w), W)``, ``w = max(m, x2 − x1)``; the
    same for y. Used by the tracker on its state after map-back (stark.md §2.2).
    """
    x, y, w, h = (float(v) for v in np.asarray(box_xywh, dtype=np.float64).reshape(4))
    x1 = min(max(0.0, x), width - margin)
    x2 = min(max(margin, x + w), float(width))
    y1 = min(max(0.0, y), height - margin)
    y2 = min(max(margin, y + h), float(height))
    return np.array([x1, y1, max(margin, x2 - x1), max(margin, y2 - y1)], dtype=np.float64)


def jitter_box(
    box_xywh: np.ndarray, center: float, scale: float, rng: np.random.Generator
) -> np.ndarray:
    """STARK training jitter (stark.md §3.2).

    ``w' = w·exp(N(0,1)·scale)``, ``h'`` likewise (independently); the centre moves by
    ``sqrt(w'·h')·center·(U(0,1) − 0.5)`` on each axis. ``center = scale = 0`` returns the box.
    Draw order (2 normals, then 2 uniforms) is fixed so a seeded ``rng`` reproduces exactly.
    """
    x, y, w, h = (float(v) for v in np.asarray(box_xywh, dtype=np.float64).reshape(4))
    n = rng.standard_normal(2)
    u = rng.random(2)
    wj = w * math.exp(n[0] * scale)
    hj = h * math.exp(n[1] * scale)
    shift = math.sqrt(wj * hj) * center
    cx = x + 0.5 * w + shift * (u[0] - 0.5)
    cy = y + 0.5 * h + shift * (u[1] - 0.5)
    return np.array([cx - 0.5 * wj, cy - 0.5 * hj, wj, hj], dtype=np.float64)

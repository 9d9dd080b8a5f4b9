"""Fixed per-modality input encodings shared by training and tracking.

The network never sees a value whose meaning changes from frame to frame: thermal counts go
through a configured fixed range (or a counts → °C window), depth in metres through a fixed metric
range, RGB through the ImageNet mean/std its pretrained backbones expect. Per-frame min–max scaling
(the habit of the RGB-D forks) makes the same distance a different input value every frame, so it
exists here only as the explicitly configured ``tir_mode="per_crop"`` (thermal AGC emulation).

All encoders take numpy crops, single ``(H, W[, 3])`` or batched ``(B, H, W[, 3])``, and return
``torch.float32`` tensors ``(B, C, H, W)``. ``InputEncoding`` holds the configuration; it lives in
``core`` because the data pipeline, the tracker and the model config all need the same one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # torch is imported where a tensor is made: `tirdtrack --help` stays light
    import torch

from .modalities import MODALITIES, MODALITY_SPECS
from .sequence import TirEncoding

__all__ = [
    "IMAGENET_MEAN",
    "IMAGENET_STD",
    "TIR_MODES",
    "InputEncoding",
    "encode",
    "encode_depth",
    "encode_rgb",
    "encode_tir",
    "input_channels",
    "tir_as_rgb8",
]

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

#: ``range``: raw counts → [0, 1] over [tir_min, tir_max]; ``celsius``: counts → °C with the
#: sequence's calibration, then [0, 1] over [tir_min, tir_max] °C; ``agc``: 8-bit AGC video / 255;
#: ``per_crop``: min–max of each crop (AGC emulation; only when configured).
TIR_MODES = ("range", "celsius", "agc", "per_crop")


@dataclass(frozen=True)
class InputEncoding:
    """How each modality's crop is turned into network input (part of the model config).

    Depth encoding: a return at ``d`` metres maps to
    ``1 - 0.9 * clip((d - min) / (max - min), 0, 1)``, i.e. near = 1.0, far = 0.1, and "no return"
    (0 m) stays exactly 0.0 — next to "very far", which is where missing LiDAR returns usually are
    (sky, open doors, glass). With ``depth_valid_channel`` a second channel carries the 0/1
    validity mask.

    ``tir_agc_mode``: how 8-bit AGC frames (no temperatures in them) are encoded by a model whose
    ``tir_mode`` needs raw counts (``range``/``celsius``): ``""`` refuses them, ``"per_crop"``
    stretches each crop. A model meant for both kinds of camera is trained with some samples in
    that mode (``data.augment.tir_agc_prob``).
    """

    tir_mode: str = "range"
    tir_min: float = 0.0
    tir_max: float = 65535.0
    depth_min_m: float = 0.5
    depth_max_m: float = 10.0
    depth_valid_channel: bool = False
    tir_agc_mode: str = ""

    def __post_init__(self) -> None:
        if self.tir_mode not in TIR_MODES:
            raise ValueError(
                f"input encoding: tir_mode must be one of {TIR_MODES}, got {self.tir_mode!r}"
            )
        if self.tir_agc_mode not in ("", "per_crop", "agc"):
            raise ValueError(
                "input encoding: tir_agc_mode must be '', 'per_crop' or 'agc', got "
                f"{self.tir_agc_mode!r}"
            )
        if not self.tir_max > self.tir_min:
            raise ValueError(
                f"input encoding: tir_max ({self.tir_max}) must exceed tir_min ({self.tir_min})"
            )
        if not (self.depth_max_m > self.depth_min_m >= 0.0):
            raise ValueError(
                f"input encoding: need 0 <= depth_min_m < depth_max_m, got "
                f"[{self.depth_min_m}, {self.depth_max_m}]"
            )


def input_channels(modality: str, encoding: InputEncoding) -> int:
    """Channels of the encoded tensor for ``modality``: its image's (``core.modalities``; "tir"
    1, "rgb" 3), plus depth's validity channel where the encoding asks for one."""
    if modality not in MODALITY_SPECS:
        raise ValueError(f"unknown modality {modality!r}; expected one of {MODALITIES}")
    extra = 1 if modality == "depth" and encoding.depth_valid_channel else 0
    return MODALITY_SPECS[modality].image_channels + extra


def _batched_gray(crop: np.ndarray, what: str) -> np.ndarray:
    if crop.ndim == 2:
        return crop[None]
    if crop.ndim == 3:
        return crop
    raise ValueError(f"{what}: expected (H, W) or (B, H, W), got shape {crop.shape}")


def encode_tir(
    crop: np.ndarray,
    encoding: TirEncoding | None,
    mode: str = "range",
    value_min: float = 0.0,
    value_max: float = 65535.0,
    agc_mode: str = "",
) -> torch.Tensor:
    """Thermal crop(s) → ``(B, 1, H, W)`` float32 in [0, 1].

    Args:
        crop: ``(H, W)`` or ``(B, H, W)`` thermal pixels as stored (uint16 counts or uint8 AGC).
        encoding: the sequence's ``TirEncoding`` (``None``: inferred from the dtype, uint8 = AGC).
        mode: one of ``TIR_MODES``.
        value_min, value_max: the fixed window (counts for ``range``, °C for ``celsius``).
        agc_mode: the mode AGC frames fall back to when ``mode`` needs raw counts (``""``:
            refuse them).

    Raises:
        ValueError: AGC frames with a counts/°C mode (their values are not counts), or ``celsius``
            without a calibration.
    """
    x = _batched_gray(np.asarray(crop), "encode_tir")
    is_agc = encoding.kind == "agc" if encoding is not None else x.dtype == np.uint8
    if is_agc and agc_mode and mode in ("range", "celsius"):
        mode = agc_mode
    if mode == "agc":
        if encoding is not None:
            full = float(encoding.max_value)
        else:
            full = float(np.iinfo(x.dtype).max) if x.dtype.kind == "u" else 255.0
        out = x.astype(np.float32) / full
    elif mode == "per_crop":
        xf = x.astype(np.float32)
        # Crops are zero-padded where they leave the image (core.crop). Padding must not take
        # part in the stretch: with raw counts (~30000 for a room) a zero minimum would squeeze
        # the whole image into the top few per cent. The window is taken over the pixels > 0
        # (a radiometric frame never reads 0; an AGC frame's true zeros map to 0 either way)
        # and padding stays 0.
        valid = xf > 0
        big = np.float32(np.finfo(np.float32).max)
        lo = np.where(valid, xf, big).min(axis=(1, 2), keepdims=True)
        hi = np.where(valid, xf, -big).max(axis=(1, 2), keepdims=True)
        stretched = (xf - lo) / np.maximum(hi - lo, 1e-12)
        # A flat crop has no contrast to stretch; map it to 0 rather than divide by zero.
        out = np.where(valid & (hi > lo), np.clip(stretched, 0.0, 1.0), 0.0)
    elif mode in ("range", "celsius"):
        if is_agc:
            raise ValueError(
                f"encode_tir: mode {mode!r} needs raw counts but the frames are "
                "8-bit AGC; configure tir_mode='agc'"
            )
        if mode == "celsius":
            if encoding is None:
                raise ValueError("encode_tir: mode 'celsius' needs the sequence's TirEncoding")
            values = encoding.counts_to_c(x)
        else:
            values = x.astype(np.float32)
        out = np.clip((values - value_min) / (value_max - value_min), 0.0, 1.0)
    else:
        raise ValueError(f"encode_tir: mode must be one of {TIR_MODES}, got {mode!r}")
    import torch

    return torch.from_numpy(np.ascontiguousarray(out, dtype=np.float32)).unsqueeze(1)


def encode_depth(
    crop_m: np.ndarray, min_m: float, max_m: float, valid_channel: bool = False
) -> torch.Tensor:
    """Metric depth crop(s) → ``(B, 1 or 2, H, W)`` float32 (see ``InputEncoding``).

    Args:
        crop_m: ``(H, W)`` or ``(B, H, W)`` float depth in metres, 0 (or non-finite) = no return.
        min_m, max_m: the fixed metric range; returns outside it saturate at 1.0 / 0.1.
        valid_channel: append the 0/1 validity mask as a second channel.
    """
    d = _batched_gray(np.asarray(crop_m, dtype=np.float32), "encode_depth")
    valid = np.isfinite(d) & (d > 0.0)
    t = np.clip((np.where(valid, d, max_m) - min_m) / (max_m - min_m), 0.0, 1.0)
    x = np.where(valid, 1.0 - 0.9 * t, 0.0).astype(np.float32)
    chans = [x, valid.astype(np.float32)] if valid_channel else [x]
    import torch

    return torch.from_numpy(np.ascontiguousarray(np.stack(chans, axis=1)))


def tir_as_rgb8(frame: np.ndarray, low_pct: float = 1.0, high_pct: float = 99.0) -> np.ndarray:
    """A thermal frame as the 8-bit grey RGB image an RGB tracker would be shown: ``(H, W, 3)``.

    8-bit (AGC) frames are replicated as they are; 16-bit counts or float frames are stretched
    linearly between their ``low_pct`` and ``high_pct`` percentiles (a camera's histogram AGC in
    its simplest form). Used to run an RGB(-D) tracker on TIR(-D) data, as the paper did with its
    RGB-D baselines.
    """
    x = np.asarray(frame)
    if x.ndim == 3 and x.shape[-1] == 1:
        x = x[..., 0]
    if x.ndim != 2:
        raise ValueError(f"tir_as_rgb8: expected an (H, W) thermal frame, got shape {x.shape}")
    if x.dtype == np.uint8:
        grey = x
    else:
        xf = x.astype(np.float32)
        lo, hi = np.percentile(xf, [low_pct, high_pct])
        scale = 255.0 / max(float(hi - lo), 1e-6)
        grey = np.clip((xf - lo) * scale, 0.0, 255.0).round().astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


def encode_rgb(crop: np.ndarray) -> torch.Tensor:
    """RGB uint8 crop(s) ``(H, W, 3)`` or ``(B, H, W, 3)`` → ImageNet-normalised ``(B, 3, H, W)``.

    Channel order must already be RGB (OpenCV reads BGR; STARK converts before normalising).
    """
    x = np.asarray(crop)
    if x.ndim == 3:
        x = x[None]
    if x.ndim != 4 or x.shape[-1] != 3:
        raise ValueError(f"encode_rgb: expected (H, W, 3) or (B, H, W, 3), got shape {x.shape}")
    mean = np.asarray(IMAGENET_MEAN, dtype=np.float32)
    std = np.asarray(IMAGENET_STD, dtype=np.float32)
    out = (x.astype(np.float32) / 255.0 - mean) / std
    import torch

    return torch.from_numpy(np.ascontiguousarray(out.transpose(0, 3, 1, 2)))


def encode(
    modality: str,
    crop: np.ndarray,
    encoding: InputEncoding,
    tir_encoding: TirEncoding | None = None,
) -> torch.Tensor:
    """Encode one modality's crop(s) as the model config says; see the per-modality functions."""
    if modality == "tir":
        return encode_tir(
            crop,
            tir_encoding,
            encoding.tir_mode,
            encoding.tir_min,
            encoding.tir_max,
            encoding.tir_agc_mode,
        )
    if modality == "depth":
        return encode_depth(
            crop, encoding.depth_min_m, encoding.depth_max_m, encoding.depth_valid_channel
        )
    if modality == "rgb":
        return encode_rgb(crop)
    raise ValueError(f"unknown modality {modality!r}; expected tir, depth or rgb")

"""Thermal sources: PNG/TIFF stills (8/16-bit), MP4/AVI video (8-bit), HIKMICRO radiometric JPEG.

All readers return single-channel frames as the sensor stored them: ``uint16`` raw counts or
``uint8`` AGC intensity. Three-channel files whose channels are equal (grey saved as colour, as
RGBT234 does) are reduced to one channel; truly colour-mapped frames (a palette) are refused unless
``allow_palette=True``, because palette colours are not monotonic in temperature and their
luminance is only a rough stand-in.

HIKMICRO (Pocket2, B-series) radiometric stills ``HM*.jpeg`` concatenate several JPEGs, an
``HDRI`` block and a ZIP (reference §1.2). The block starts with the ASCII magic ``HDRI``; the
uint32 little-endian fields at +12, +16 and +20 hold width, height and data size (``w·h·2 + 1024``);
the raw frame follows at +44 as row-major little-endian uint16. The raw values are detector counts,
not a fixed-point temperature (HIKMICRO's own conversion is per image).
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "HikmicroFrame",
    "iter_thermal_video",
    "read_hikmicro_jpeg",
    "read_thermal_image",
    "to_single_channel",
]

log = logging.getLogger(__name__)

_HDRI = b"HDRI"
_HDRI_DATA_OFFSET = 44


@dataclass(frozen=True)
class HikmicroFrame:
    """The raw radiometric frame of a HIKMICRO still: ``raw`` ``(H, W)`` uint16 counts."""

    raw: np.ndarray
    width: int
    height: int
    offset: int


def to_single_channel(img: np.ndarray, source: str, allow_palette: bool = False) -> np.ndarray:
    """``(H, W)`` or ``(H, W, 3|4)`` → ``(H, W)``; see the module docstring for colour frames."""
    if img.ndim == 2:
        return img
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"{source}: expected a 1- or 3-channel image, got shape {img.shape}")
    c = img[..., :3]
    if np.array_equal(c[..., 0], c[..., 1]) and np.array_equal(c[..., 0], c[..., 2]):
        return np.ascontiguousarray(c[..., 0])
    # JPEG chroma noise makes grey frames differ by a few levels; accept that as grey.
    spread = int(np.abs(c.astype(np.int32) - c.mean(axis=2, keepdims=True)).max())
    if spread <= 8 and img.dtype == np.uint8:
        return np.rint(c.mean(axis=2)).astype(np.uint8)
    if not allow_palette:
        raise ValueError(
            f"{source}: a colour-mapped (palette) thermal frame (channels differ by up to "
            f"{spread}); record a greyscale/white-hot stream, or pass allow_palette=True to use "
            "its luminance"
        )
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(c), cv2.COLOR_RGB2GRAY)


def read_hikmicro_jpeg(path: str | Path) -> HikmicroFrame:
    """The uint16 raw frame of a HIKMICRO radiometric JPEG (module docstring).

    Raises:
        ValueError: no ``HDRI`` block, implausible header, or a frame cut short (names the file).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"thermal file not found: {path}")
    data = path.read_bytes()
    off = data.find(_HDRI)
    if off < 0:
        raise ValueError(f"{path}: no HDRI block; not a HIKMICRO radiometric JPEG")
    if off + _HDRI_DATA_OFFSET > len(data):
        raise ValueError(f"{path}: HDRI header truncated at byte {off}")
    w, h, size = struct.unpack_from("<III", data, off + 12)
    if not (0 < w <= 4096 and 0 < h <= 4096):
        raise ValueError(f"{path}: HDRI block at byte {off} declares an implausible {w}x{h} frame")
    if size != w * h * 2 + 1024:
        log.warning("%s: HDRI data size %d, expected w*h*2+1024 = %d", path, size, w * h * 2 + 1024)
    start = off + _HDRI_DATA_OFFSET
    if start + w * h * 2 > len(data):
        raise ValueError(
            f"{path}: HDRI frame {w}x{h} needs {w * h * 2} bytes from byte {start}, "
            f"file has {len(data) - start}; the file is truncated"
        )
    raw = np.frombuffer(data, dtype="<u2", count=w * h, offset=start).reshape(h, w)
    return HikmicroFrame(raw.astype(np.uint16), int(w), int(h), off)


def read_thermal_image(path: str | Path, *, allow_palette: bool = False) -> np.ndarray:
    """One thermal still → ``(H, W)`` uint8 or uint16.

    PNG/TIFF/BMP/JPEG through :func:`tirdtrack.io.images.read_image` (truncation-checked); a JPEG
    carrying an ``HDRI`` block is read as its radiometric uint16 frame instead of the palette image.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"thermal file not found: {path}")
    if path.suffix.lower() in (".jpg", ".jpeg"):
        with open(path, "rb") as f:
            if _HDRI in f.read():
                return read_hikmicro_jpeg(path).raw
    from tirdtrack.io.images import read_image

    img = read_image(path)
    if img.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"{path}: thermal pixels must be uint8 or uint16, got {img.dtype}")
    return to_single_channel(img, str(path), allow_palette)


def iter_thermal_video(
    path: str | Path, *, allow_palette: bool = False
) -> Iterator[tuple[int, np.ndarray]]:
    """Frames of an MP4/AVI thermal video: ``(t_ns from the container, (H, W) uint8)``.

    Video codecs carry 8-bit frames only (the camera's AGC output, reference §1.2).
    """
    import cv2

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"thermal video not found: {path}")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ValueError(f"{path}: cannot open the video (unknown container or codec)")
    fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
    k = 0
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            # Constant-frame-rate containers: index / fps is exact; backends differ on whether
            # POS_MSEC is the current or the next frame, so it is only the fallback.
            if fps > 0:
                t_ns = round(k * 1e9 / fps)
            else:
                t_ns = round(cap.get(cv2.CAP_PROP_POS_MSEC) * 1e6)
            yield t_ns, to_single_channel(frame[..., ::-1], f"{path} frame {k}", allow_palette)
            k += 1
    finally:
        cap.release()
    if k == 0:
        raise ValueError(f"{path}: the video has no decodable frame")

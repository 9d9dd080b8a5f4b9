"""PNG / JPEG reading and writing with truncation detection.

``cv2.imread`` on a truncated file either returns ``None`` or, worse, a partly grey image with only
a libpng/libjpeg warning on stderr. We therefore read the bytes once, check that the file ends with
its format's end marker (PNG ``IEND`` chunk, JPEG ``EOI``), and decode from the same buffer, so the
check costs no extra I/O and no extra decode. Arrays are returned as stored: single-channel files
as ``(H, W)``, colour files as ``(H, W, 3)`` in **RGB** order (cv2's BGR never leaves this module).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from tirdtrack.core.atomic import atomic_write_bytes
from tirdtrack.core.camera import image_size_fault
from tirdtrack.core.errors import read_bytes_bounded

from . import DatasetError

__all__ = ["IMAGE_SUFFIXES", "read_image", "read_image_size", "write_image"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# The IEND chunk is always the same 12 bytes: zero length, type, CRC.
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"
_JPEG_SOI = b"\xff\xd8"
_JPEG_EOI = b"\xff\xd9"
# Some cameras pad JPEG files after EOI; look for the marker in this many trailing bytes.
_JPEG_TAIL = 64

_MODES = {
    "unchanged": cv2.IMREAD_UNCHANGED,
    "gray": cv2.IMREAD_GRAYSCALE,
    "color": cv2.IMREAD_COLOR,
}


#: largest image file read (a raw 16-bit 16384x4096 TIFF is 128 MiB).
MAX_IMAGE_FILE_BYTES = 256 << 20


def _read_bytes(path: Path) -> np.ndarray:
    data = read_bytes_bounded(path, MAX_IMAGE_FILE_BYTES)
    return np.frombuffer(data, dtype=np.uint8)


def _check_complete(path: Path, buf: np.ndarray) -> None:
    """Raise ``DatasetError`` if a PNG or JPEG buffer lacks its end marker."""
    head = buf[:8].tobytes()
    if head.startswith(_PNG_SIGNATURE):
        # IEND normally ends the file; tolerate a few trailing bytes some writers append.
        if _PNG_IEND not in buf[-64:].tobytes():
            raise DatasetError(
                f"{path}: truncated PNG ({buf.size} bytes, no IEND chunk at the end)"
            )
    elif head.startswith(_JPEG_SOI) and _JPEG_EOI not in buf[-_JPEG_TAIL:].tobytes():
        raise DatasetError(f"{path}: truncated JPEG ({buf.size} bytes, no end-of-image marker)")


_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}  # start-of-frame markers


def _header_size(buf: np.ndarray) -> tuple[int, int] | None:
    """``(width, height)`` the PNG IHDR or JPEG SOF header claims, or ``None`` if not found."""
    head = buf[:24].tobytes()
    if head.startswith(_PNG_SIGNATURE):
        if len(head) < 24 or head[12:16] != b"IHDR":
            return None
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if head.startswith(_JPEG_SOI):
        data = buf[: 1 << 20].tobytes()  # SOF comes after the tables, well inside 1 MiB
        i = 2
        while i + 9 <= len(data):
            if data[i] != 0xFF:
                return None
            marker = data[i + 1]
            if marker == 0xFF:  # fill byte
                i += 1
                continue
            if marker in _JPEG_SOF:
                h = int.from_bytes(data[i + 5 : i + 7], "big")
                w = int.from_bytes(data[i + 7 : i + 9], "big")
                return w, h
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # markers without length
                i += 2
                continue
            i += 2 + int.from_bytes(data[i + 2 : i + 4], "big")
    return None


def read_image(path: str | Path, mode: str = "unchanged") -> np.ndarray:
    """Decode one image file, refusing truncated or undecodable ones.

    Args:
        path: a PNG, JPEG, BMP or TIFF file.
        mode: ``"unchanged"`` (bit depth and channel count as stored: uint16 PNGs stay uint16),
            ``"gray"`` (``(H, W)`` uint8; for JPEG the decoder's luma channel) or ``"color"``
            (``(H, W, 3)`` uint8 RGB).

    Returns:
        ``(H, W)`` or ``(H, W, 3)`` (``(H, W, 4)`` RGBA for 4-channel files with
        ``"unchanged"``) array, C-contiguous.

    Raises:
        DatasetError: missing, truncated or undecodable file (the message names it).
    """
    path = Path(path)
    flag = _MODES.get(mode)
    if flag is None:
        raise ValueError(f"read_image: mode must be one of {sorted(_MODES)}, got {mode!r}")
    buf = _read_bytes(path)
    if buf.size == 0:
        raise DatasetError(f"{path}: empty file")
    _check_complete(path, buf)
    size = _header_size(buf)
    # Checked before decoding: a 200-byte PNG may claim 65535x65535 (a 12 GiB allocation).
    fault = None if size is None else image_size_fault(*size)
    if fault is not None:
        raise DatasetError(path, f"header claims {fault}")
    try:
        img = cv2.imdecode(buf, flag)
    except cv2.error as exc:
        raise DatasetError(path, f"not a decodable image ({exc.err or exc})") from None
    if img is None:
        raise DatasetError(f"{path}: not a decodable image")
    if img.ndim == 3:
        code = cv2.COLOR_BGRA2RGBA if img.shape[2] == 4 else cv2.COLOR_BGR2RGB
        img = cv2.cvtColor(img, code)
    return img


def read_image_size(path: str | Path) -> tuple[int, int]:
    """``(width, height)`` of an image, from the PNG header when possible (no decode)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror or exc}") from None
    if head.startswith(_PNG_SIGNATURE) and len(head) == 24 and head[12:16] == b"IHDR":
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    img = read_image(path)
    return int(img.shape[1]), int(img.shape[0])


# PNG rows are filtered with "Sub" (each sample minus its left neighbour) rather than libpng's
# per-row adaptive choice: on the project's 16-bit thermal and depth frames it encodes 1.5-2x
# faster and the thermal frames decode ~1.5x faster, for files within 10 % of the size. Any PNG
# decoder reads them; the pixels are the same (lossless). Older OpenCV builds lack the flag.
_PNG_FILTER = getattr(cv2, "IMWRITE_PNG_FILTER", None)
_PNG_FILTER_SUB = getattr(cv2, "IMWRITE_PNG_FILTER_SUB", None)


def _png_params(level: int) -> list[int]:
    params = [cv2.IMWRITE_PNG_COMPRESSION, int(level)]
    if level > 0 and _PNG_FILTER is not None and _PNG_FILTER_SUB is not None:
        params += [_PNG_FILTER, _PNG_FILTER_SUB]
    return params


def write_image(path: str | Path, image: np.ndarray, png_compression: int = 1) -> Path:
    """Write ``image`` losslessly or as the suffix says; colour input is RGB order.

    Args:
        path: destination; the suffix picks the format (``.png`` keeps uint16).
        image: ``(H, W)`` uint8/uint16 or ``(H, W, 3)`` uint8 RGB.
        png_compression: zlib level 0–9; 1 is fast to write and decodes as fast as 9. Rows
            are Sub-filtered at levels 1–9 (fastest on thermal and depth frames).

    Raises:
        ValueError: unsupported shape or dtype, or the encoder failed.
    """
    path = Path(path)
    img = np.asarray(image)
    if img.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"{path}: images must be uint8 or uint16, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif img.ndim != 2:
        raise ValueError(f"{path}: expected (H, W) or (H, W, 3), got shape {img.shape}")
    params = _png_params(png_compression) if path.suffix.lower() == ".png" else []
    ok, enc = cv2.imencode(path.suffix, img, params)
    if not ok:
        raise ValueError(f"{path}: encoding as {path.suffix} failed")
    return atomic_write_bytes(path, enc.tobytes(), fsync=False)

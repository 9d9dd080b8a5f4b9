"""Readers for tracking-dataset layouts users already have, mapped to the same :class:`Sequence`.

- GOT-10k: ``00000001.jpg`` …, ``groundtruth.txt``, ``absence.label``, ``cover.label``,
  ``meta_info.ini`` → rgb;
- LSOTB-TIR / PTB-TIR: ``img/0001.jpg`` …, ``groundtruth_rect.txt`` → tir;
- RGBT234: ``infrared/00001i.jpg``, ``visible/00001v.jpg``, ``infrared.txt``, ``visible.txt``
  → tir, rgb;
- DepthTrack: ``color/00000001.jpg``, ``depth/00000001.png`` (uint16 mm), ``groundtruth.txt``
  → rgb, depth.

Boxes are kept as the source writes them (``x, y, w, h`` pixels, top-left); these benchmarks do not
all state whether they count from 0 or 1, so ``one_based=True`` shifts ``x, y`` by −1 when a user
knows theirs is 1-based (OTB-style MATLAB annotations). The foreign habits for an absent target
(``0,0,0,0``, ``w`` or ``h`` ≤ 0, ``nan``) all become ``nan`` rows. A modality a layout lacks is
absent from the ``Sequence`` — nothing is invented.
"""

from __future__ import annotations

import configparser
import logging
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.core.depth import DEPTH_SCALE_M, depth_to_metres
from tirdtrack.core.errors import read_text_bounded
from tirdtrack.core.sequence import Sequence, SequenceMeta, TirEncoding

from . import DatasetError
from .images import IMAGE_SUFFIXES, read_image
from .sequence_folder import read_groundtruth, read_text_lines

__all__ = ["numbered_images", "read_depthtrack", "read_got10k", "read_lsotb", "read_rgbt234"]

log = logging.getLogger(__name__)

#: A numbered frame file: optional constant prefix/suffix around the number (``00001i.jpg``).
_NUMBERED_RE = re.compile(r"^(\D*)(\d+)(\D*)$")
_JPEG_SUFFIXES = (".jpg", ".jpeg")


def numbered_images(folder: Path) -> list[Path]:
    """Image files of ``folder`` in frame order, refusing gaps in the numbering.

    Files are ``<prefix><number><suffix>.<ext>`` with one prefix, suffix and extension for the whole
    folder; other files (``.txt``, thumbnails with another pattern) are ignored.

    Raises:
        DatasetError: folder missing, no images, mixed patterns, or a missing number.
    """
    if not folder.is_dir():
        raise DatasetError(f"{folder}: folder missing")
    groups: dict[tuple[str, str, str], dict[int, str]] = {}
    with os.scandir(folder) as it:
        for entry in it:
            stem, ext = os.path.splitext(entry.name)
            if ext.lower() not in IMAGE_SUFFIXES:
                continue
            match = _NUMBERED_RE.match(stem)
            if match:
                key = (match.group(1), match.group(3), ext)
                groups.setdefault(key, {})[int(match.group(2))] = entry.name
    if not groups:
        raise DatasetError(f"{folder}: no numbered image files ({', '.join(IMAGE_SUFFIXES)})")
    # Mixed patterns (``i000.jpg`` beside ``000001.jpg``, a known LasHeR pitfall) make the frame
    # order a guess; refuse instead of interleaving them.
    if len(groups) > 1:
        patterns = sorted(f"{p}N{s}{e}" for p, s, e in groups)
        raise DatasetError(f"{folder}: mixed frame name patterns {patterns}; expected one")
    (prefix, suffix, ext), frames = next(iter(groups.items()))
    first, last = min(frames), max(frames)
    if len(frames) != last - first + 1:
        missing = next(i for i in range(first, last + 1) if i not in frames)
        width = len(frames[first]) - len(prefix) - len(suffix) - len(ext)
        name = f"{prefix}{missing:0{width}d}{suffix}{ext}"
        raise DatasetError(
            f"{folder / name}: frame {missing - first} missing "
            f"({len(frames)} files numbered {first}..{last})"
        )
    return [folder / frames[i] for i in range(first, last + 1)]


class _ForeignLoader:
    """Loads frame ``i`` of one modality of a foreign layout, checking its size (picklable).

    ``shape`` is learnt from frame 0 by :func:`_make_loaders`; later frames must match it.
    """

    def __init__(self, modality: str, files: list[Path]) -> None:
        self.modality = modality
        self.files = files
        self.shape: tuple[int, ...] | None = None

    def decode(self, index: int) -> np.ndarray:
        """The frame as stored, TIR reduced to one channel (no size check)."""
        path = self.files[index]
        if self.modality == "rgb":
            return read_image(path, "color")
        if self.modality == "tir" and path.suffix.lower() in _JPEG_SUFFIXES:
            # TIR JPEGs are grey stored as 3 equal channels; the decoder's luma is that grey.
            return read_image(path, "gray")
        img = read_image(path, "unchanged")
        if self.modality == "tir" and img.ndim == 3:
            img = _to_gray(img)
        return img

    def __call__(self, index: int) -> np.ndarray:
        img = self.decode(index)
        path = self.files[index]
        if self.shape is not None and img.shape != self.shape:
            raise DatasetError(
                f"{path}: {self.modality} frame {index} has shape {img.shape}, "
                f"expected {self.shape} like the first frame"
            )
        if self.modality == "depth":
            if img.dtype != np.uint16:
                raise DatasetError(
                    f"{path}: depth frame {index} is {img.dtype}, expected uint16 millimetres"
                )
            return depth_to_metres(img, DEPTH_SCALE_M)
        return img


def _to_gray(img: np.ndarray) -> np.ndarray:
    """One channel of a 3-equal-channel grey image, else its luma (for 3- or 4-channel input)."""
    if (
        img.shape[2] == 3
        and np.array_equal(img[..., 0], img[..., 1])
        and np.array_equal(img[..., 0], img[..., 2])
    ):
        return np.ascontiguousarray(img[..., 0])
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(img[..., :3]), cv2.COLOR_RGB2GRAY)


def _make_loaders(
    files: dict[str, list[Path]], where: Path
) -> tuple[dict[str, _ForeignLoader], int, int, int, np.dtype]:
    """Loaders for each modality; all must have the same frame count and image size.

    Returns ``(loaders, n_frames, width, height, tir_dtype)`` (``tir_dtype`` uint8 if no TIR).
    """
    counts = {m: len(f) for m, f in files.items()}
    if len(set(counts.values())) != 1:
        raise DatasetError(f"{where}: frame counts differ between modalities: {counts}")
    loaders = {m: _ForeignLoader(m, f) for m, f in files.items()}
    # Foreign layouts declare no size: frame 0 of each modality defines it, later frames are
    # checked against it as they load (no extra decode).
    first = {m: loader(0) for m, loader in loaders.items()}
    sizes = {m: (int(img.shape[1]), int(img.shape[0])) for m, img in first.items()}
    if len(set(sizes.values())) != 1:
        raise DatasetError(
            f"{where}: first frames differ in size between modalities "
            f"({', '.join(f'{m} {w}x{h}' for m, (w, h) in sizes.items())}); "
            "modalities must be co-registered"
        )
    for m, loader in loaders.items():
        loader.shape = first[m].shape
    w, h = next(iter(sizes.values()))
    tir_dtype = first["tir"].dtype if "tir" in first else np.dtype(np.uint8)
    return loaders, next(iter(counts.values())), w, h, tir_dtype


def _opened(seq: Sequence) -> Sequence:
    log.info(
        "%s: %s layout, %d frames, %dx%d, %s, target absent in %d",
        seq.path,
        seq.meta.provenance.get("layout"),
        len(seq),
        seq.meta.width,
        seq.meta.height,
        "+".join(seq.modalities),
        int(seq.absent.sum()),
    )
    return seq


def _tir_encoding(dtype: np.dtype) -> TirEncoding:
    if dtype == np.uint16:
        return TirEncoding(bit_depth=16, kind="raw")
    return TirEncoding(bit_depth=8, kind="agc")


def _shift(gt: np.ndarray, one_based: bool) -> np.ndarray:
    if one_based:
        gt = gt.copy()
        gt[:, :2] -= 1.0
    return gt


def _meta(root: Path, **fields: Any) -> SequenceMeta:
    """``SequenceMeta(**fields)``; a value it refuses (a folder name that is no valid sequence
    name, say) becomes a DatasetError naming the folder."""
    try:
        return SequenceMeta(**fields)
    except ValueError as exc:
        raise DatasetError(root, str(exc)) from None


def _read_label(path: Path, n: int) -> np.ndarray | None:
    """A GOT-10k ``*.label`` file: one integer per frame; ``None`` if the file does not exist."""
    if not path.exists():
        return None
    lines = [ln.strip() for ln in read_text_lines(path)]
    values = np.empty(len(lines), dtype=np.int64)
    for i, ln in enumerate(lines):
        try:
            values[i] = int(float(ln))
        except (ValueError, OverflowError):
            raise DatasetError(f"{path}: line {i + 1}: not an integer ({ln!r})") from None
    if values.size != n:
        raise DatasetError(f"{path}: {values.size} labels for {n} frames")
    return values


def _parse_fps(text: str) -> float | None:
    match = re.match(r"^\s*(\d+(?:\.\d*)?)\s*(hz|fps)?\s*$", text, re.IGNORECASE)
    return float(match.group(1)) if match else None


def read_got10k(path: str | Path, one_based: bool = False) -> Sequence:
    """A GOT-10k sequence folder (RGB only).

    ``absence.label`` (1 = absent) turns rows to ``nan``; ``cover.label`` (0–8, 0 = no visible
    part) and ``cut_by_image.label`` become per-frame arrays ``cover`` (uint8) and
    ``cut_by_image`` (bool). ``meta_info.ini`` goes into ``attributes`` (its ``anno_fps`` sets
    ``fps``). The test split gives only the first box: the other rows are ``nan`` and
    ``extra["groundtruth"] == "first_frame_only"``.
    """
    root = Path(path)
    files = numbered_images(root)
    loaders, n, w, h, _ = _make_loaders({"rgb": files}, root)
    gt_file = root / "groundtruth.txt"
    gt = _shift(read_groundtruth(gt_file, strict=False), one_based)
    extra: dict[str, Any] = {}
    # The GOT-10k test split publishes only the initial box; unknown is not absent, so say so.
    if gt.shape[0] == 1 and n > 1:
        gt = np.vstack([gt, np.full((n - 1, 4), np.nan)])
        extra["groundtruth"] = "first_frame_only"
    elif gt.shape[0] != n:
        raise DatasetError(f"{gt_file}: {gt.shape[0]} boxes for {n} frames in {root}")
    per_frame: dict[str, np.ndarray] = {}
    absence = _read_label(root / "absence.label", n)
    if absence is not None:
        gt[absence.astype(bool)] = np.nan
    cover = _read_label(root / "cover.label", n)
    if cover is not None:
        per_frame["cover"] = cover.astype(np.uint8)
    cut = _read_label(root / "cut_by_image.label", n)
    if cut is not None:
        per_frame["cut_by_image"] = cut.astype(bool)
    attributes: dict[str, Any] = {}
    fps = 10.0  # GOT-10k's annotation rate when meta_info.ini does not state it
    ini = root / "meta_info.ini"
    if ini.exists():
        parser = configparser.ConfigParser(interpolation=None)
        try:
            parser.read_string(read_text_bounded(ini, 1 << 20), source=str(ini))
        except configparser.Error as exc:
            raise DatasetError(f"{ini}: not a readable .ini file ({exc})") from None
        for section in parser.sections():
            attributes.update(parser.items(section))
        fps = _parse_fps(str(attributes.get("anno_fps", ""))) or fps
        if not (math.isfinite(fps) and 0 < fps <= 10_000):
            raise DatasetError(ini, f"anno_fps {attributes['anno_fps']!r} is not a frame rate")
    meta = _meta(
        root,
        name=root.name,
        n_frames=n,
        width=w,
        height=h,
        fps=fps,
        tir=None,
        attributes=attributes,
        provenance={"layout": "got10k", "source": str(root)},
        extra=extra,
    )
    return _opened(Sequence(meta, gt, loaders, per_frame=per_frame, path=str(root)))


def read_lsotb(path: str | Path, one_based: bool = False) -> Sequence:
    """An LSOTB-TIR / PTB-TIR (OTB-style) sequence: ``img/`` frames and ``groundtruth_rect.txt``.

    TIR only; 8-bit (or 3-channel grey) frames give an ``agc`` encoding, 16-bit PNGs ``raw``.
    """
    root = Path(path)
    gt_file = root / "groundtruth_rect.txt"
    if not gt_file.exists() and (root / "groundtruth.txt").exists():
        gt_file = root / "groundtruth.txt"
    loaders, n, w, h, tir_dtype = _make_loaders({"tir": numbered_images(root / "img")}, root)
    gt = _shift(read_groundtruth(gt_file, n_frames=n, strict=False), one_based)
    meta = _meta(
        root,
        name=root.name,
        n_frames=n,
        width=w,
        height=h,
        tir=_tir_encoding(tir_dtype),
        provenance={"layout": "lsotb", "source": str(root)},
    )
    return _opened(Sequence(meta, gt, loaders, path=str(root)))


def read_rgbt234(path: str | Path, one_based: bool = False, with_rgb: bool = True) -> Sequence:
    """An RGBT234 (or GTOT-style) sequence: ``infrared/`` + ``visible/`` and their box files.

    The thermal image is the reference: ``gt_xywh`` comes from ``infrared.txt``; ``visible.txt``
    (when present) becomes the per-frame array ``visible_xywh`` ``(N, 4)``. The benchmark's
    infrared JPEGs are 8-bit AGC grey stored as 3 equal channels and load as ``(H, W)`` uint8.
    ``with_rgb=False`` ignores ``visible/`` (e.g. when its frames are not the thermal size, which
    is refused: modalities of a ``Sequence`` share one pixel grid).
    """
    root = Path(path)
    files = {"tir": numbered_images(root / "infrared")}
    if with_rgb and (root / "visible").is_dir():
        files["rgb"] = numbered_images(root / "visible")
    loaders, n, w, h, tir_dtype = _make_loaders(files, root)
    gt = _shift(read_groundtruth(root / "infrared.txt", n_frames=n, strict=False), one_based)
    per_frame = {}
    if (root / "visible.txt").exists():
        per_frame["visible_xywh"] = _shift(
            read_groundtruth(root / "visible.txt", n_frames=n, strict=False), one_based
        )
    meta = _meta(
        root,
        name=root.name,
        n_frames=n,
        width=w,
        height=h,
        tir=_tir_encoding(tir_dtype),
        provenance={"layout": "rgbt234", "source": str(root)},
    )
    return _opened(Sequence(meta, gt, loaders, per_frame=per_frame, path=str(root)))


def read_depthtrack(path: str | Path, one_based: bool = False) -> Sequence:
    """A DepthTrack / CDTB-style sequence: ``color/``, ``depth/`` (uint16 mm), ``groundtruth.txt``.

    No thermal: the ``Sequence`` has ``rgb`` and ``depth`` only and ``meta.tir`` is ``None``. Depth
    is a dense sensor map (``depth_kind="dense"``), metres in memory, 0 = no return.
    """
    root = Path(path)
    files = {"rgb": numbered_images(root / "color"), "depth": numbered_images(root / "depth")}
    loaders, n, w, h, _ = _make_loaders(files, root)
    gt = _shift(read_groundtruth(root / "groundtruth.txt", n_frames=n, strict=False), one_based)
    meta = _meta(
        root,
        name=root.name,
        n_frames=n,
        width=w,
        height=h,
        tir=None,
        depth_kind="dense",
        provenance={"layout": "depthtrack", "source": str(root)},
    )
    return _opened(Sequence(meta, gt, loaders, path=str(root)))

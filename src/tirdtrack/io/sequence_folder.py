"""The project's sequence folder: write it, read it back as a validated lazy :class:`Sequence`.

Layout (``docs/dataset-format.md`` has the full specification)::

    <sequence>/
      meta.json            schema-versioned SequenceMeta + modalities + per-frame file
      groundtruth.txt      one x,y,w,h line per frame, nan,nan,nan,nan = target absent
      tir/000000.png       (H, W) uint16 raw counts or uint8 AGC, as meta.json "tir" declares
      depth/000000.png     (H, W) uint16, depth / depth_scale_m (millimetres), 0 = no return
      rgb/000000.png       (H, W, 3) uint8, co-registered to the thermal image
      per_frame.npz        optional named arrays with first axis N (e.g. visible_fraction)

Validation is done where it is cheap: on open, the folder listings (one ``os.scandir`` per
modality) must name exactly frames ``0..N-1``, the ground truth must parse, and the first frame of
every modality is decoded and checked; every later frame is checked when it is loaded (shape and
dtype come with the decode, so the check costs nothing extra).
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from tirdtrack.core.atomic import atomic_write, atomic_write_text
from tirdtrack.core.depth import depth_to_metres, depth_to_raw
from tirdtrack.core.errors import read_text_bounded
from tirdtrack.core.modalities import modality_spec
from tirdtrack.core.sequence import MODALITIES, Sequence, SequenceMeta

from . import DatasetError
from .images import read_image, write_image
from .meta import META_FILE, PER_FRAME_FILE, read_meta, write_meta
from .npyfile import read_npz_checked

# depth_to_metres is core.depth's (the one metres <-> millimetres conversion), re-exported.
__all__ = [
    "GROUNDTRUTH_FILE",
    "SequenceWriter",
    "depth_to_metres",
    "frame_name",
    "read_groundtruth",
    "read_sequence",
    "write_groundtruth",
    "write_sequence",
]

log = logging.getLogger(__name__)

GROUNDTRUTH_FILE = "groundtruth.txt"
#: Frames are named by their 0-based index, zero-padded to 6 digits (more if N > 10^6).
_FRAME_DIGITS = 6
_FRAME_RE = re.compile(r"^(\d+)\.png$")
_SPLIT_RE = re.compile(r"[,\s]+")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: names ``numpy.savez`` takes as its own keyword arguments.
_NPZ_RESERVED = ("file", "args", "allow_pickle")
#: largest text file (ground truth, results, list.txt): a million lines of boxes fit 5 times.
MAX_TEXT_BYTES = 256 << 20


def frame_name(index: int) -> str:
    """File name of frame ``index`` inside a modality folder, e.g. ``000042.png``."""
    return f"{index:0{_FRAME_DIGITS}d}.png"


# -- ground truth ------------------------------------------------------------------------------
def _format_value(v: float) -> str:
    # Shortest string parsing back to the same double ("173", "10.1", "nan"): exact and readable.
    return np.format_float_positional(v, trim="-") if math.isfinite(v) else "nan"


def write_groundtruth(path: str | Path, gt_xywh: np.ndarray) -> Path:
    """Write ``(N, 4)`` boxes as ``x,y,w,h`` lines; absent rows (any nan) as ``nan,nan,nan,nan``.

    Raises:
        ValueError: wrong shape, a partly-nan row, infinite values or a non-positive size.
    """
    path = Path(path)
    gt = np.asarray(gt_xywh, dtype=np.float64)
    if gt.ndim != 2 or gt.shape[1] != 4:
        raise ValueError(f"{path}: ground truth must be (N, 4), got shape {gt.shape}")
    _validate_boxes(gt, str(path), first_line=1)
    lines = [
        "nan,nan,nan,nan" if np.isnan(row[0]) else ",".join(_format_value(float(v)) for v in row)
        for row in gt
    ]
    return atomic_write_text(path, "".join(line + "\n" for line in lines), encoding="ascii")


def _validate_boxes(gt: np.ndarray, where: str, first_line: int) -> None:
    """Each row must be fully nan (absent) or finite with w > 0 and h > 0."""
    nan = np.isnan(gt)
    bad_partial = nan.any(axis=1) & ~nan.all(axis=1)
    present = ~nan.any(axis=1)
    bad_inf = present & ~np.isfinite(gt).all(axis=1)
    bad_size = present & ~bad_inf & ((gt[:, 2] <= 0) | (gt[:, 3] <= 0))
    for mask, fault in (
        (bad_partial, "mixes nan and numbers (absent must be nan,nan,nan,nan)"),
        (bad_inf, "has an infinite value"),
        (bad_size, "has a non-positive width or height (w and h must be > 0)"),
    ):
        rows = np.flatnonzero(mask)
        if rows.size:
            r = int(rows[0])
            box = ",".join(_format_value(float(v)) for v in gt[r])
            more = f" (and {rows.size - 1} more lines)" if rows.size > 1 else ""
            raise DatasetError(
                f"{where}: line {r + first_line} (frame {r}): box {box} {fault}{more}"
            )


def read_text_lines(path: Path) -> list[str]:
    """Lines of a UTF-8 text file (BOM dropped, trailing blank lines removed).

    Raises:
        DatasetError: the file is missing, a folder or a symlink loop, over
            :data:`MAX_TEXT_BYTES`, or not UTF-8 text; the message names it.
    """
    text = read_text_bounded(path, MAX_TEXT_BYTES)
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    return lines


def read_groundtruth(
    path: str | Path, n_frames: int | None = None, strict: bool = True
) -> np.ndarray:
    """Parse a box file: one ``x,y,w,h`` line per frame, comma, tab or space separated.

    Args:
        path: the text file.
        n_frames: if given, the number of lines must equal it.
        strict: the project format: every row must be fully ``nan`` or finite with ``w, h > 0``.
            ``False`` is for foreign layouts, whose absent frames are written ``0,0,0,0`` or with
            ``w, h <= 0`` (the DepthTrack/VOT habit): such rows become ``nan``.

    Returns:
        ``(N, 4)`` float64 ``x, y, w, h`` in pixels, ``nan`` rows where the target is absent.

    Raises:
        DatasetError: unreadable file, a line without exactly 4 numbers, an invalid box (strict),
            or a line count other than ``n_frames``; the message names the file and line.
    """
    path = Path(path)
    lines = read_text_lines(path)
    rows = np.empty((len(lines), 4), dtype=np.float64)
    for i, line in enumerate(lines):
        parts = [p for p in _SPLIT_RE.split(line.strip()) if p]
        if len(parts) != 4:
            raise DatasetError(
                f"{path}: line {i + 1}: expected 4 values x,y,w,h, got {len(parts)} "
                f"({line.strip()!r})"
            )
        try:
            rows[i] = [float(p) for p in parts]
        except ValueError:
            raise DatasetError(f"{path}: line {i + 1}: not a number in {line.strip()!r}") from None
    if strict:
        _validate_boxes(rows, str(path), first_line=1)
    else:
        nan = np.isnan(rows).any(axis=1) | ~np.isfinite(rows).all(axis=1)
        absent = nan | (rows[:, 2] <= 0) | (rows[:, 3] <= 0)
        if absent.any():
            log.debug("%s: %d rows mark the target absent", path, int(absent.sum()))
        rows[absent] = np.nan
    if n_frames is not None and rows.shape[0] != n_frames:
        raise DatasetError(f"{path}: {rows.shape[0]} boxes for {n_frames} frames")
    return rows


# -- writing -----------------------------------------------------------------------------------
def _check_frame(arr: np.ndarray, modality: str, index: int, meta: SequenceMeta) -> None:
    h, w = meta.height, meta.width
    channels = modality_spec(modality).image_channels
    expected_shape = (h, w, channels) if channels > 1 else (h, w)
    if arr.shape != expected_shape:
        raise ValueError(
            f"write_sequence {meta.name}: {modality} frame {index} has shape {arr.shape}, "
            f"expected {expected_shape}"
        )


def _encode_depth(depth_m: np.ndarray, index: int, meta: SequenceMeta) -> np.ndarray:
    """float32 metres → uint16 in units of ``depth_scale_m``; refuses what the format can't hold."""
    d = np.asarray(depth_m)
    if d.dtype == np.uint16:
        raise ValueError(
            f"write_sequence {meta.name}: depth frame {index} is uint16; pass metres as float32"
        )
    try:
        return depth_to_raw(d, meta.depth_scale_m)
    except ValueError as exc:
        fault = str(exc)
        if fault.startswith("reaches"):
            fault += "; clip the range upstream or declare a larger depth_scale_m"
        raise ValueError(f"write_sequence {meta.name}: depth frame {index} {fault}") from None


def write_sequence(
    out_dir: str | Path,
    meta: SequenceMeta,
    gt_xywh: np.ndarray,
    tir: Iterable[np.ndarray] | None,
    depth_m: Iterable[np.ndarray] | None = None,
    rgb: Iterable[np.ndarray] | None = None,
    per_frame: Mapping[str, np.ndarray] | None = None,
    *,
    png_compression: int = 1,
) -> Path:
    """Write a sequence folder that :func:`read_sequence` reads back exactly.

    Args:
        out_dir: the sequence folder (created; must not already hold a ``meta.json``).
        meta: its metadata; ``meta.n_frames`` frames are expected from every given modality.
        gt_xywh: ``(N, 4)`` float boxes, ``nan`` rows where the target is absent.
        tir: ``N`` arrays ``(H, W)``, uint8 or uint16 as ``meta.tir.bit_depth`` says (``None``:
            no thermal, then ``meta.tir`` must be ``None`` too).
        depth_m: ``N`` arrays ``(H, W)`` float32 metres, 0 = no return; stored as uint16
            ``round(depth_m / meta.depth_scale_m)``, so depth is quantised to the scale (1 mm).
        rgb: ``N`` arrays ``(H, W, 3)`` uint8, RGB order, co-registered to the thermal image.
        per_frame: named arrays with first axis ``N`` (stored in ``per_frame.npz``, dtype kept).
        png_compression: zlib level 0–9 of the PNGs. Noisy raw thermal barely compresses: level 0
            makes files ~1.5× larger but decodes ~5× faster (``docs/dataset-format.md``).

    Returns:
        ``out_dir`` as a ``Path``.

    Raises:
        ValueError: a frame of the wrong shape/dtype, a frame count other than ``meta.n_frames``,
            depth beyond what uint16 holds, invalid boxes, or an existing sequence at ``out_dir``.
    """
    streams = {"tir": tir, "depth": depth_m, "rgb": rgb}
    modalities = tuple(m for m in MODALITIES if streams[m] is not None)
    gt, arrays = _check_annotations(meta, gt_xywh, per_frame)
    writer = SequenceWriter(out_dir, meta, modalities, png_compression=png_compression)
    n = meta.n_frames
    for m in modalities:
        count = 0
        for i, frame in enumerate(streams[m] or ()):
            if i >= n:
                raise ValueError(f"write_sequence {meta.name}: more than {n} {m} frames given")
            writer.write_frame(m, i, frame)
            count += 1
        if count != n:
            raise ValueError(f"write_sequence {meta.name}: {count} {m} frames given for {n} frames")
    return writer.finish(gt, arrays)


def _check_annotations(
    meta: SequenceMeta, gt_xywh: np.ndarray, per_frame: Mapping[str, np.ndarray] | None
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The ground truth as ``(N, 4)`` float64 and the per-frame arrays, or a ValueError."""
    n = meta.n_frames
    gt = np.asarray(gt_xywh, dtype=np.float64)
    if gt.shape != (n, 4):
        raise ValueError(
            f"write_sequence {meta.name}: ground truth shape {gt.shape}, expected ({n}, 4)"
        )
    arrays = {k: np.asarray(v) for k, v in (per_frame or {}).items()}
    for k, v in arrays.items():
        if not _NAME_RE.match(k) or k in _NPZ_RESERVED:
            raise ValueError(
                f"write_sequence {meta.name}: per-frame name {k!r} must be an identifier "
                f"(letters, digits, _) other than {', '.join(_NPZ_RESERVED)}"
            )
        if v.ndim == 0 or v.shape[0] != n or v.dtype == object:
            raise ValueError(
                f"write_sequence {meta.name}: per-frame '{k}' must be a numeric array with first "
                f"axis {n}, got shape {v.shape} dtype {v.dtype}"
            )
    return gt, arrays


class SequenceWriter:
    """A sequence folder written frame by frame, in any order, then finished.

    :func:`write_sequence` is this with the frames given in order. Writers that produce frames
    in several processes (the simulator's ``--workers``) make one writer before forking: each
    process calls :meth:`write_frame` for its frames (every file is written atomically, and
    nothing else is shared), and the parent calls :meth:`finish`, which checks that every frame
    of every modality is on disk and writes ``groundtruth.txt``, ``per_frame.npz`` and, last,
    ``meta.json`` — a folder without it is recognisably an unfinished write.
    """

    def __init__(
        self,
        out_dir: str | Path,
        meta: SequenceMeta,
        modalities: tuple[str, ...],
        *,
        png_compression: int = 1,
    ) -> None:
        out = Path(out_dir)
        if (out / META_FILE).exists():
            raise ValueError(
                f"{out}: already holds a sequence ({META_FILE} exists); not overwriting"
            )
        if not modalities:
            raise ValueError(f"write_sequence {meta.name}: no modality given (tir, depth_m or rgb)")
        unknown = [m for m in modalities if m not in MODALITIES]
        if unknown:
            raise ValueError(f"write_sequence {meta.name}: unknown modality {unknown[0]!r}")
        if ("tir" not in modalities) != (meta.tir is None):
            raise ValueError(
                f"write_sequence {meta.name}: meta.tir is {meta.tir} but tir frames "
                f"{'were not' if 'tir' not in modalities else 'were'} given; they must agree"
            )
        for m in modalities:
            # Frames left by an earlier, aborted write would be mixed into this one: refuse.
            if (out / m).is_dir() and any(_FRAME_RE.match(e.name) for e in os.scandir(out / m)):
                raise ValueError(
                    f"{out / m}: already holds frame files (an unfinished earlier write?); "
                    "remove the folder first"
                )
        self.out, self.meta = out, meta
        self.modalities = tuple(m for m in MODALITIES if m in modalities)
        self.png_compression = png_compression
        tir_bits = 16 if meta.tir is None else meta.tir.bit_depth
        self._tir_dtype = np.dtype(np.uint8 if tir_bits == 8 else np.uint16)
        for m in self.modalities:
            (out / m).mkdir(parents=True, exist_ok=True)

    def write_frame(self, modality: str, index: int, frame: np.ndarray) -> None:
        """Check frame ``index`` of ``modality`` against the metadata and write it (atomic)."""
        meta = self.meta
        if modality not in self.modalities:
            raise ValueError(f"write_sequence {meta.name}: {modality} is not a declared modality")
        if not 0 <= index < meta.n_frames:
            raise ValueError(
                f"write_sequence {meta.name}: {modality} frame {index} outside "
                f"0..{meta.n_frames - 1}"
            )
        arr = np.asarray(frame)
        _check_frame(arr, modality, index, meta)
        if modality == "tir" and arr.dtype != self._tir_dtype:
            bits = 8 if self._tir_dtype == np.uint8 else 16
            raise ValueError(
                f"write_sequence {meta.name}: tir frame {index} is {arr.dtype}, meta declares "
                f"{bits}-bit ({self._tir_dtype.name})"
            )
        if modality == "rgb" and arr.dtype != np.uint8:
            raise ValueError(
                f"write_sequence {meta.name}: rgb frame {index} is {arr.dtype}, not uint8"
            )
        if modality == "depth":
            arr = _encode_depth(arr, index, meta)
        write_image(self.out / modality / frame_name(index), arr, self.png_compression)

    def finish(
        self, gt_xywh: np.ndarray, per_frame: Mapping[str, np.ndarray] | None = None
    ) -> Path:
        """Check that every frame was written, then write the annotations and ``meta.json``."""
        meta = self.meta
        gt, arrays = _check_annotations(meta, gt_xywh, per_frame)
        for m in self.modalities:
            with os.scandir(self.out / m) as it:
                present = {e.name for e in it if _FRAME_RE.match(e.name)}
            missing = [i for i in range(meta.n_frames) if frame_name(i) not in present]
            if missing:
                raise ValueError(
                    f"write_sequence {meta.name}: {m} frame {missing[0]} was never written"
                    f" ({len(missing)} of {meta.n_frames} missing)"
                )
        write_groundtruth(self.out / GROUNDTRUTH_FILE, gt)
        if arrays:
            atomic_write(self.out / PER_FRAME_FILE, lambda f: np.savez(f, **arrays))  # type: ignore[arg-type]
        write_meta(self.out / META_FILE, meta, self.modalities, tuple(arrays))
        return self.out


# -- reading -----------------------------------------------------------------------------------
def _list_frames(folder: Path, n: int) -> list[Path]:
    """Frame files ``0..n-1`` of one modality folder, or a DatasetError naming the first fault.

    Names must be exactly :func:`frame_name` (``000042.png``); ``42.png`` beside it would make the
    frame order ambiguous, so any other ``<digits>.png`` is an error too.
    """
    if not folder.is_dir():
        raise DatasetError(f"{folder}: folder missing (meta.json lists this modality)")
    with os.scandir(folder) as it:
        present = {e.name for e in it if _FRAME_RE.match(e.name)}
    expected = [frame_name(i) for i in range(n)]
    missing = [i for i, name in enumerate(expected) if name not in present]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise DatasetError(
            f"{folder / expected[missing[0]]}: frame {missing[0]} missing{more}; "
            f"meta.json declares {n} frames"
        )
    extra = sorted(present.difference(expected))
    if extra:
        index = int(extra[0].split(".")[0])
        what = (
            f"frame {index} beyond the {n} frames meta.json declares"
            if index >= n
            else (f"not a frame name (frame {index} is {frame_name(index)})")
        )
        raise DatasetError(f"{folder / extra[0]}: {what} ({len(extra)} unexpected files)")
    return [folder / name for name in expected]


class _FrameLoader:
    """Loads frame ``i`` of one modality and checks it against ``meta.json`` (picklable)."""

    def __init__(self, modality: str, files: list[Path], meta: SequenceMeta) -> None:
        self.modality = modality
        self.files = files
        hw = (meta.height, meta.width)
        channels = modality_spec(modality).image_channels
        self.shape = (*hw, channels) if channels > 1 else hw
        if modality == "tir":
            bits = 16 if meta.tir is None else meta.tir.bit_depth
            self.dtype = np.dtype(np.uint8 if bits == 8 else np.uint16)
        else:
            self.dtype = np.dtype(np.uint16 if modality == "depth" else np.uint8)
        self.scale = meta.depth_scale_m

    def raw(self, index: int) -> np.ndarray:
        """The stored array of frame ``index`` (depth as uint16), validated."""
        path = self.files[index]
        img = read_image(path, "unchanged")
        if img.shape != self.shape:
            raise DatasetError(
                f"{path}: {self.modality} frame {index} has shape {img.shape}, "
                f"meta.json declares {self.shape}"
            )
        if img.dtype != self.dtype:
            raise DatasetError(
                f"{path}: {self.modality} frame {index} is {img.dtype}, "
                f"meta.json declares {self.dtype.name}"
            )
        return img

    def __call__(self, index: int) -> np.ndarray:
        img = self.raw(index)
        if self.modality == "depth":
            return depth_to_metres(img, self.scale)
        return img


def read_sequence(path: str | Path, check_all_frames: bool = False) -> Sequence:
    """Open a project sequence folder as a lazily loaded, validated :class:`Sequence`.

    Args:
        path: the folder holding ``meta.json``.
        check_all_frames: decode every frame of every modality now (slow; ``tirdtrack inspect
            --all-frames``) instead of only the first one.

    Raises:
        DatasetError: anything inconsistent, naming the file and the line or frame: malformed
            ``meta.json``, a missing or extra frame file, a modality folder meta.json does not
            declare, bad ground truth, a frame of the wrong size or dtype, a truncated PNG,
            per-frame arrays missing or of the wrong length.
    """
    root = Path(path)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder")
    mf = read_meta(root / META_FILE)
    meta = mf.meta
    n = meta.n_frames
    for m in MODALITIES:
        if m not in mf.modalities and (root / m).is_dir():
            raise DatasetError(
                f"{root / m}: folder present but {root / META_FILE} 'modalities' lists only "
                f"{list(mf.modalities)}"
            )
    if ("tir" in mf.modalities) != (meta.tir is not None):
        raise DatasetError(
            f"{root / META_FILE}: 'tir' is {meta.tir} but 'modalities' is {list(mf.modalities)}"
        )
    gt = read_groundtruth(root / GROUNDTRUTH_FILE, n_frames=n)
    loaders: dict[str, _FrameLoader] = {}
    for m in mf.modalities:
        loader = _FrameLoader(m, _list_frames(root / m, n), meta)
        for i in range(n) if check_all_frames else range(min(n, 1)):
            loader.raw(i)
        loaders[m] = loader
    per_frame = _read_per_frame(root, mf.per_frame_file, mf.per_frame_keys, n)
    log.debug("%s: %d frames, %s, per-frame %s", root, n, "+".join(loaders), sorted(per_frame))
    return Sequence(meta, gt, loaders, per_frame=per_frame, path=str(root))


def _read_per_frame(
    root: Path, file: str | None, keys: tuple[str, ...], n: int
) -> dict[str, np.ndarray]:
    if file is None:
        if (root / PER_FRAME_FILE).exists():
            raise DatasetError(
                f"{root / PER_FRAME_FILE}: present but meta.json declares no per_frame"
            )
        return {}
    p = root / file
    if not p.exists() and not p.is_symlink():
        raise DatasetError(f"{p}: file not found (meta.json 'per_frame' names it)")
    # Headers checked against the bytes before allocation; numeric dtypes only (docs).
    arrays = read_npz_checked(p)
    if set(arrays) != set(keys):
        raise DatasetError(
            f"{p}: holds arrays {sorted(arrays)}, meta.json 'per_frame' declares {sorted(keys)}"
        )
    for k, v in arrays.items():
        if v.ndim == 0 or v.shape[0] != n:
            raise DatasetError(
                f"{p}: array '{k}' has shape {v.shape}, first axis must be {n} frames"
            )
    return {k: arrays[k] for k in keys}

"""Tracking result files in the layout pytracking, GOT-10k and VOT users know.

One folder per tracker run, four files per sequence::

    <results>/<seq>.txt               x,y,w,h per frame (pixels); line 1 = the initialisation box
    <results>/<seq>_confidence.value  presence confidence per frame (an empty line reads as 0, VOT)
    <results>/<seq>_time.txt          seconds per frame
    <results>/<seq>_range.txt         range_m,bearing_rad per frame; nan,nan = no depth support

Readers accept comma, tab or space separators (pytracking writes tabs, GOT-10k commas). Every fault
— wrong line count, a NaN or infinite box, a negative size, a negative time — raises
:class:`~tirdtrack.io.DatasetError` naming the file and the line. Writers go through a temporary
file and a rename, and the box file is written last, so a sequence whose ``<seq>.txt`` exists is
complete (the runner relies on this to skip finished sequences).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.sequence import sequence_name_fault

from . import DatasetError
from .sequence_folder import read_text_lines

__all__ = [
    "SequenceResult",
    "has_results",
    "list_results",
    "read_boxes",
    "read_results",
    "read_values",
    "result_paths",
    "write_results",
]

_SPLIT_RE = re.compile(r"[,\s]+")
_SUFFIX = {
    "boxes": ".txt",
    "confidence": "_confidence.value",
    "time": "_time.txt",
    "range": "_range.txt",
}


@dataclass(frozen=True)
class SequenceResult:
    """A tracker's output on one sequence.

    Attributes:
        boxes_xywh: ``(N, 4)`` float64, pixels; row 0 is the initialisation box.
        confidence: ``(N,)`` float64 presence confidence in ``[0, 1]`` (or any monotone score).
        time_s: ``(N,)`` float64 seconds spent on each frame (frame 0: initialisation).
        range_m: ``(N,)`` float64 metres to the target, NaN where depth gave no support.
        bearing_rad: ``(N,)`` float64 horizontal bearing, radians, positive to the right.
    """

    boxes_xywh: np.ndarray
    confidence: np.ndarray | None = None
    time_s: np.ndarray | None = None
    range_m: np.ndarray | None = None
    bearing_rad: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(np.asarray(self.boxes_xywh).shape[0])


def result_paths(results_dir: str | Path, seq_name: str) -> dict[str, Path]:
    """Paths of the four files of ``seq_name`` (keys ``boxes, confidence, time, range``).

    Raises:
        DatasetError: ``seq_name`` is no single path component (``../x``, ``a/b``, too long), so
            the files could land outside ``results_dir``.
    """
    d = Path(results_dir)
    fault = sequence_name_fault(seq_name)
    if fault is not None:
        raise DatasetError(d, f"cannot hold results: {fault}")
    return {k: d / f"{seq_name}{s}" for k, s in _SUFFIX.items()}


def _fmt(v: float) -> str:
    # shortest string that parses back to the same double: exact round trips, short files
    return np.format_float_positional(v, trim="-") if math.isfinite(v) else "nan"


def _atomic_write(path: Path, lines: list[str]) -> None:
    atomic_write_text(path, "".join(line + "\n" for line in lines), encoding="ascii")


def _check_column(name: str, v: np.ndarray | None, n: int, seq_name: str) -> np.ndarray | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{seq_name}: {name} has shape {a.shape}, expected ({n},)")
    return a


def write_results(results_dir: str | Path, seq_name: str, result: SequenceResult) -> Path:
    """Write ``result`` as the files of :func:`result_paths`; returns the box file's path.

    Raises:
        ValueError: a box that is not finite or has a negative size, or a column whose length
            differs from the number of boxes (nothing is written then).
    """
    paths = result_paths(results_dir, seq_name)
    boxes = np.asarray(result.boxes_xywh, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4:
        raise ValueError(f"{seq_name}: boxes must be (N, 4), got {boxes.shape}")
    _validate_boxes(boxes, str(paths["boxes"]))
    n = boxes.shape[0]
    conf = _check_column("confidence", result.confidence, n, seq_name)
    time_s = _check_column("time_s", result.time_s, n, seq_name)
    rng = _check_column("range_m", result.range_m, n, seq_name)
    bearing = _check_column("bearing_rad", result.bearing_rad, n, seq_name)
    Path(results_dir).mkdir(parents=True, exist_ok=True)
    if conf is not None:
        _atomic_write(paths["confidence"], [_fmt(float(c)) for c in conf])
    if time_s is not None:
        _atomic_write(paths["time"], [_fmt(float(t)) for t in time_s])
    if rng is not None or bearing is not None:
        r = rng if rng is not None else np.full(n, np.nan)
        b = bearing if bearing is not None else np.full(n, np.nan)
        lines = [f"{_fmt(float(x))},{_fmt(float(y))}" for x, y in zip(r, b, strict=True)]
        _atomic_write(paths["range"], lines)
    # the box file last: its presence with N lines is what marks the sequence as finished
    _atomic_write(paths["boxes"], [",".join(_fmt(float(v)) for v in row) for row in boxes])
    return paths["boxes"]


def _validate_boxes(boxes: np.ndarray, where: str) -> None:
    for mask, fault in (
        (~np.isfinite(boxes).all(axis=1), "is not finite (results must never hold NaN)"),
        ((boxes[:, 2] < 0) | (boxes[:, 3] < 0), "has a negative width or height"),
    ):
        rows = np.flatnonzero(mask)
        if rows.size:
            r = int(rows[0])
            box = ",".join(_fmt(float(v)) for v in boxes[r])
            raise DatasetError(f"{where}: line {r + 1} (frame {r}): box {box} {fault}")


def _parse(path: Path, n_frames: int | None, width: int, empty: float | None) -> np.ndarray:
    lines = read_text_lines(path)
    if n_frames is not None and len(lines) != n_frames:
        raise DatasetError(f"{path}: {len(lines)} lines for {n_frames} frames")
    out = np.empty((len(lines), width), dtype=np.float64)
    for i, line in enumerate(lines):
        parts = [p for p in _SPLIT_RE.split(line.strip()) if p]
        if not parts and empty is not None:
            out[i] = empty  # VOT leaves the initialisation frame's confidence empty
            continue
        if len(parts) != width:
            raise DatasetError(
                f"{path}: line {i + 1}: expected {width} value(s), got {len(parts)} "
                f"({line.strip()!r})"
            )
        try:
            out[i] = [float(p) for p in parts]
        except ValueError:
            raise DatasetError(f"{path}: line {i + 1}: not a number in {line.strip()!r}") from None
    return out


def read_boxes(path: str | Path, n_frames: int | None = None) -> np.ndarray:
    """``(N, 4)`` float64 boxes from a ``<seq>.txt`` file; validated (finite, sizes ≥ 0)."""
    path = Path(path)
    boxes = _parse(path, n_frames, 4, None)
    _validate_boxes(boxes, str(path))
    return boxes


def read_values(
    path: str | Path, n_frames: int | None = None, what: str = "confidence"
) -> np.ndarray:
    """``(N,)`` float64 from a one-value-per-line file.

    ``what`` is ``"confidence"`` (finite; an empty line reads as 0 as in VOT) or ``"time"``
    (finite, ≥ 0).
    """
    path = Path(path)
    v = _parse(path, n_frames, 1, 0.0 if what == "confidence" else None)[:, 0]
    bad = ~np.isfinite(v) if what == "confidence" else ~np.isfinite(v) | (v < 0)
    rows = np.flatnonzero(bad)
    if rows.size:
        r = int(rows[0])
        fault = "is not finite" if what == "confidence" else "is not a finite time ≥ 0 s"
        raise DatasetError(f"{path}: line {r + 1} (frame {r}): {what} {_fmt(float(v[r]))} {fault}")
    return v


def _read_range(path: Path, n_frames: int | None) -> tuple[np.ndarray, np.ndarray]:
    v = _parse(path, n_frames, 2, None)
    rows = np.flatnonzero(v[:, 0] < 0)
    if rows.size:
        r = int(rows[0])
        raise DatasetError(f"{path}: line {r + 1} (frame {r}): negative range {_fmt(v[r, 0])} m")
    return v[:, 0], v[:, 1]


def read_results(
    results_dir: str | Path, seq_name: str, n_frames: int | None = None
) -> SequenceResult:
    """Read a sequence's result files; companions that do not exist come back as ``None``.

    Raises:
        DatasetError: a missing box file or any malformed file (file and line named); every file
            must have ``n_frames`` lines when it is given, else as many as the box file.
    """
    paths = result_paths(results_dir, seq_name)
    boxes = read_boxes(paths["boxes"], n_frames)
    n = boxes.shape[0]
    conf = (
        read_values(paths["confidence"], n, "confidence") if paths["confidence"].is_file() else None
    )
    time_s = read_values(paths["time"], n, "time") if paths["time"].is_file() else None
    rng = bearing = None
    if paths["range"].is_file():
        rng, bearing = _read_range(paths["range"], n)
    return SequenceResult(boxes, conf, time_s, rng, bearing)


def has_results(results_dir: str | Path, seq_name: str, n_frames: int) -> bool:
    """True if ``<seq>.txt`` exists with exactly ``n_frames`` lines (a finished sequence)."""
    path = result_paths(results_dir, seq_name)["boxes"]
    if not path.is_file():
        return False
    return len(read_text_lines(path)) == n_frames


def list_results(results_dir: str | Path) -> list[str]:
    """Sequence names with a box file in ``results_dir``, sorted."""
    d = Path(results_dir)
    if not d.is_dir():
        raise DatasetError(f"{d}: results folder not found")
    return sorted(
        p.name[:-4]
        for p in d.glob("*.txt")
        if not p.name.endswith(_SUFFIX["time"])
        and not p.name.endswith(_SUFFIX["range"])
        and not p.name.startswith(".")
    )

"""What the annotator keeps on disk, in the sequence folder beside ``meta.json``.

``groundtruth.txt``
    the annotation in the project's format (``docs/dataset-format.md``), every frame.
``keyframes.json``
    the user's keyframes (the input the boxes are derived from), with the revision it holds.
``keyframes.journal``
    one JSON line per edit made since ``keyframes.json`` was written, each flushed and fsync'd
    before the page is told the edit is stored; replayed on the next start, so a crash or a
    killed server loses nothing that was acknowledged.
``annotate_tracks.npz``
    the tracker runs (derived data, a cache: a restart need not track again); ignored when the
    tracker changed.
``groundtruth.orig.txt``
    a copy of a ``groundtruth.txt`` that held boxes before the first annotation was saved.

Every file is replaced atomically (temporary file in the same folder, fsync, rename).
"""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import logging
import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.io import DatasetError
from tirdtrack.io.sequence_folder import GROUNDTRUTH_FILE, write_groundtruth

from .state import Keyframe, Run, RunKey, check_box

__all__ = [
    "BACKUP_FILE",
    "JOURNAL_FILE",
    "KEYFRAMES_FILE",
    "KEYFRAMES_FORMAT",
    "LOCK_FILE",
    "TRACKS_FILE",
    "Journal",
    "KeyframeFile",
    "SequenceLock",
    "apply_edit",
    "atomic_write_bytes",
    "backup_groundtruth",
    "read_keyframes",
    "read_tracks",
    "write_groundtruth_atomic",
    "write_keyframes",
    "write_tracks",
]

log = logging.getLogger(__name__)

KEYFRAMES_FILE = "keyframes.json"
JOURNAL_FILE = "keyframes.journal"
TRACKS_FILE = "annotate_tracks.npz"
BACKUP_FILE = "groundtruth.orig.txt"
LOCK_FILE = ".annotate.lock"
KEYFRAMES_FORMAT = "tirdtrack-keyframes"
_FORMAT_VERSION = 1


def _fsync_dir(folder: Path) -> None:
    # the rename itself must reach the disk, not only the file's data
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_bytes(path: Path, write: Callable[[io.BufferedWriter], None]) -> Path:
    """Write ``path`` through a temporary file in the same folder, fsync'd, then renamed."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(path.parent)
    return path


def write_groundtruth_atomic(path: Path, boxes_xywh: np.ndarray) -> Path:
    """``groundtruth.txt`` in the project's format (``io.write_groundtruth``), atomically."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write_groundtruth(tmp, boxes_xywh)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(path.parent)
    return path


def backup_groundtruth(folder: Path) -> Path | None:
    """Copy a ``groundtruth.txt`` holding any box to ``groundtruth.orig.txt``, once.

    Called before the first save of a sequence that has no ``keyframes.json`` yet: ground truth
    that came from elsewhere (another tool, the simulator) is never silently lost.
    """
    src = folder / GROUNDTRUTH_FILE
    dst = folder / BACKUP_FILE
    if dst.exists() or not src.is_file():
        return None
    try:
        text = src.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    if all(line.strip().lower() in ("", "nan,nan,nan,nan") for line in text.splitlines()):
        return None
    atomic_write_bytes(dst, lambda f: f.write(src.read_bytes()))
    log.info("%s: kept the earlier ground truth as %s", folder, dst.name)
    return dst


@dataclass(frozen=True)
class KeyframeFile:
    """The content of ``keyframes.json``."""

    revision: int
    keyframes: dict[int, Keyframe]


def _keyframe_from_json(item: Any, n_frames: int, width: int, height: int, where: str) -> Keyframe:
    if not isinstance(item, Mapping):
        raise DatasetError(f"{where}: a keyframe must be an object, got {item!r}")
    frame = item.get("frame")
    if not isinstance(frame, int) or isinstance(frame, bool) or not 0 <= frame < n_frames:
        raise DatasetError(f"{where}: frame {frame!r} is not a frame index 0..{n_frames - 1}")
    if item.get("absent") is True:
        return Keyframe(frame, None)
    if "box_xywh" not in item:
        raise DatasetError(f'{where}: frame {frame}: needs box_xywh or "absent": true')
    try:
        box = check_box(item["box_xywh"], width, height, f"{where}: frame {frame}")
    except ValueError as exc:
        raise DatasetError(str(exc)) from None
    return Keyframe(frame, box)  # type: ignore[arg-type]


def read_keyframes(path: Path, n_frames: int, width: int, height: int) -> KeyframeFile | None:
    """``keyframes.json`` or ``None`` when there is none.

    Raises:
        DatasetError: unreadable, not this format, or a keyframe the sequence cannot hold.
    """
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise DatasetError(
            f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}"
        ) from None
    if not isinstance(data, dict) or data.get("format") != KEYFRAMES_FORMAT:
        raise DatasetError(f"{path}: not a {KEYFRAMES_FORMAT} file")
    if data.get("format_version", 0) > _FORMAT_VERSION:
        raise DatasetError(f"{path}: format_version {data['format_version']} is newer than this")
    if data.get("n_frames") != n_frames:
        raise DatasetError(
            f"{path}: written for {data.get('n_frames')} frames, the sequence has {n_frames}"
        )
    rev = data.get("revision")
    items = data.get("keyframes")
    if not isinstance(rev, int) or rev < 0 or not isinstance(items, list):
        raise DatasetError(f"{path}: needs an integer 'revision' and a 'keyframes' list")
    out: dict[int, Keyframe] = {}
    for j, item in enumerate(items):
        kf = _keyframe_from_json(item, n_frames, width, height, f"{path}: keyframe {j}")
        if kf.frame in out:
            raise DatasetError(f"{path}: frame {kf.frame} listed twice")
        out[kf.frame] = kf
    return KeyframeFile(rev, out)


def write_keyframes(
    path: Path,
    name: str,
    n_frames: int,
    revision: int,
    keyframes: Iterable[Keyframe],
    info: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``keyframes.json`` atomically (keyframes in frame order)."""
    data: dict[str, Any] = {
        "format": KEYFRAMES_FORMAT,
        "format_version": _FORMAT_VERSION,
        "sequence": name,
        "n_frames": n_frames,
        "revision": revision,
        "keyframes": [k.to_json() for k in sorted(keyframes, key=lambda k: k.frame)],
    }
    data.update(info or {})
    # one keyframe a line: readable, and a diff shows which keyframes changed
    text = re.sub(
        r"\[\s+([-0-9.e+]+),\s+([-0-9.e+]+),\s+([-0-9.e+]+),\s+([-0-9.e+]+)\s+\]",
        r"[\1, \2, \3, \4]",
        json.dumps(data, indent=1),
    )
    text = re.sub(
        r"\{\s+(\"frame\": \d+),\s+(\"(?:box_xywh|absent)\": [^\n]*?)\s+\}", r"{\1, \2}", text
    )
    text += "\n"
    return atomic_write_bytes(path, lambda f: f.write(text.encode()))


def apply_edit(keyframes: dict[int, Keyframe], entry: Mapping[str, Any]) -> None:
    """Apply one journal entry (``set`` / ``absent`` / ``delete``) in place (validated before)."""
    frame = int(entry["frame"])
    op = entry["op"]
    if op == "set":
        keyframes[frame] = Keyframe(frame, tuple(float(v) for v in entry["box_xywh"]))  # type: ignore[arg-type]
    elif op == "absent":
        keyframes[frame] = Keyframe(frame, None)
    elif op == "delete":
        keyframes.pop(frame, None)
    else:  # pragma: no cover - read() validates ops
        raise ValueError(f"unknown edit {op!r}")


class Journal:
    """Append-only log of edits (one JSON object a line); see the module docstring."""

    def __init__(self, path: Path, n_frames: int, width: int, height: int) -> None:
        self.path = path
        self.n_frames, self.width, self.height = n_frames, width, height

    def append(self, entry: Mapping[str, Any]) -> None:
        """Write one edit and make it durable (flush + fsync) before returning."""
        line = json.dumps(dict(entry), separators=(",", ":")) + "\n"
        with open(self.path, "ab") as f:
            f.write(line.encode())
            f.flush()
            os.fsync(f.fileno())

    def read(self) -> list[dict[str, Any]]:
        """The edits in order. A last line cut short by a crash is dropped (it was never
        acknowledged: the reply follows the fsync); any other bad line is an error."""
        if not self.path.is_file():
            return []
        raw = self.path.read_bytes()
        lines = raw.split(b"\n")
        torn = lines[-1] != b""
        if torn:
            log.warning("%s: dropping an incomplete last line (written during a crash)", self.path)
        out = []
        for no, line in enumerate(lines[:-1], start=1):
            if not line.strip():
                continue
            where = f"{self.path}: line {no}"
            try:
                entry = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                raise DatasetError(f"{where}: not a JSON edit") from None
            out.append(self._check(entry, where))
        return out

    def _check(self, entry: Any, where: str) -> dict[str, Any]:
        if not isinstance(entry, dict) or entry.get("op") not in ("set", "absent", "delete"):
            raise DatasetError(f"{where}: expected an edit with op set, absent or delete")
        rev = entry.get("rev")
        if not isinstance(rev, int) or rev < 1:
            raise DatasetError(f"{where}: edit without a positive integer 'rev'")
        frame = entry.get("frame")
        if not isinstance(frame, int) or isinstance(frame, bool) or not 0 <= frame < self.n_frames:
            raise DatasetError(f"{where}: frame {frame!r} is not a frame index")
        if entry["op"] == "set":
            try:
                check_box(entry.get("box_xywh"), self.width, self.height, where)
            except ValueError as exc:
                raise DatasetError(str(exc)) from None
        return entry

    def keep_after(self, revision: int) -> None:
        """Drop the edits a snapshot at ``revision`` holds (atomically; later ones stay)."""
        rest = [e for e in self.read() if e["rev"] > revision]
        if not rest and not self.path.exists():
            return
        text = "".join(json.dumps(e, separators=(",", ":")) + "\n" for e in rest)
        atomic_write_bytes(self.path, lambda f: f.write(text.encode()))


def write_tracks(path: Path, tracker_id: str, runs: Iterable[Run]) -> Path:
    """Cache the runs (``annotate_tracks.npz``, atomically)."""
    arrays: dict[str, np.ndarray] = {"tracker_id": np.array(tracker_id)}
    for j, run in enumerate(runs):
        k = run.key
        arrays[f"key_{j}"] = np.array([k.start, k.direction, *k.box_xywh], dtype=np.float64)
        arrays[f"boxes_{j}"] = np.asarray(run.boxes_xywh[: run.done], dtype=np.float64)
        arrays[f"scores_{j}"] = np.asarray(run.scores[: run.done], dtype=np.float64)
    return atomic_write_bytes(path, lambda f: np.savez(f, **arrays))  # type: ignore[arg-type]


def read_tracks(path: Path, tracker_id: str, n_frames: int) -> dict[RunKey, Run]:
    """Cached runs, or ``{}`` when there are none, they are another tracker's or unreadable
    (a cache: a bad one is dropped with a warning and the runs are tracked again)."""
    if not path.is_file():
        return {}
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["tracker_id"]) != tracker_id:
                log.info("%s: runs of another tracker; tracking again", path)
                return {}
            runs: dict[RunKey, Run] = {}
            j = 0
            while f"key_{j}" in z:
                key_arr = z[f"key_{j}"]
                boxes, scores = z[f"boxes_{j}"], z[f"scores_{j}"]
                start, direction = int(key_arr[0]), int(key_arr[1])
                box = tuple(float(v) for v in key_arr[2:6])
                ok = (
                    key_arr.shape == (6,)
                    and direction in (-1, 1)
                    and 0 <= start < n_frames
                    and boxes.ndim == 2
                    and boxes.shape[1] == 4
                    and scores.shape == (boxes.shape[0],)
                    and 0 <= start + direction * boxes.shape[0] <= n_frames
                    and np.isfinite(boxes).all()
                )
                if not ok:
                    raise ValueError(f"run {j} is malformed")
                key = RunKey(start, direction, box)  # type: ignore[arg-type]
                runs[key] = Run(key, boxes.copy(), scores.copy(), boxes.shape[0])
                j += 1
            return runs
    except (OSError, ValueError, KeyError, IndexError) as exc:
        log.warning("%s: unreadable run cache (%s); tracking again", path, exc)
        return {}


class SequenceLock:
    """An exclusive lock on a sequence folder while one annotator serves it (``flock``)."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> None:
        """Raises ValueError when another process holds the lock (naming it)."""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.read(fd, 64).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ValueError(
                f"{self.path.parent}: already being annotated by another tirdtrack annotate "
                f"(pid {other}); stop that one first"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            # unlinked while still held, so no other process can lock the old file meanwhile
            self.path.unlink(missing_ok=True)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

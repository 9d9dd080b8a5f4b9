"""Atomic file writes: a temporary file in the target's folder, fsync, then ``os.replace``.

A reader (or a resumed job) therefore sees either the old file or the complete new one, never a
half-written file under the real name. The temporary name starts with ``.`` and holds the
process id, so concurrent writers do not collide and listings of results skip it.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import IO

__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_text"]


def atomic_write(
    path: str | Path, write: Callable[[IO[bytes]], object], fsync: bool = True
) -> Path:
    """Call ``write(f)`` on a binary temporary file beside ``path``, then rename it to ``path``.

    The temporary file is removed if ``write`` raises; the folder must exist. ``fsync=False``
    skips the flush to disk (an interrupted process still leaves no partial file; only a power
    loss could), for bulk writes such as frame images.
    """
    path = Path(path)
    # Same directory as the target, so os.replace is an atomic rename on one filesystem.
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            if fsync:
                # The data must be on disk before the rename makes it visible under its name.
                os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def atomic_write_bytes(path: str | Path, data: bytes, fsync: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(data), fsync)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode(encoding))

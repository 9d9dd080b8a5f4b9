"""The project's error for bad input, and bounded readers of text and JSON every layer shares.

:class:`DatasetError` is what every reader raises for a file that is missing, malformed or
inconsistent: a one-line message naming the file and the fault. It lives here (``core``) so that
``io``, ``models`` and ``eval`` raise the same type; ``tirdtrack.io.DatasetError`` is the same
class. It subclasses ``ValueError``, which the CLI maps to exit code 2.

The bounded readers refuse, before parsing, what would otherwise surface as a ``MemoryError``,
``RecursionError`` or an ``OSError`` without context: a file larger than its format needs, a
folder or symlink loop where a file is expected, invalid UTF-8, JSON nested deeper than any
valid file (limits in ``docs/dataset-format.md``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_JSON_BYTES",
    "MAX_NESTING",
    "DatasetError",
    "check_nesting",
    "load_json_bounded",
    "one_line",
    "read_bytes_bounded",
    "read_text_bounded",
]

#: deepest nesting of containers accepted in JSON/YAML files (valid files need < 10).
MAX_NESTING = 32
#: default size limit of a JSON/YAML file (a million-frame meta.json with t_ns is ~22 MB).
MAX_JSON_BYTES = 64 << 20


def one_line(text: str, limit: int = 1000) -> str:
    """``text`` on one line (whitespace runs folded) and at most ``limit`` characters."""
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 1] + "…"


class DatasetError(ValueError):
    """A file on disk is missing, malformed or inconsistent; the message names file and fault.

    ``DatasetError(message)`` or ``DatasetError(path, fault)``; the second form builds the
    message ``"<path>: <fault>"``. Either way the message is one line (newlines of embedded
    parser messages are folded), and ``path``/``fault`` are kept as attributes (``path`` is
    ``None`` for the one-argument form).
    """

    def __init__(self, path_or_message: object, fault: str | None = None) -> None:
        if fault is None:
            self.path: str | None = None
            self.fault = one_line(str(path_or_message))
            message = self.fault
        else:
            self.path = str(path_or_message)
            self.fault = one_line(fault)
            message = f"{self.path}: {self.fault}"
        super().__init__(message)


def _os_fault(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def read_bytes_bounded(path: str | Path, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    Raises:
        DatasetError: missing, not a regular file (a folder, a symlink loop), unreadable, or
            larger than ``max_bytes``; the message names the file.
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise DatasetError(path, f"{what} not found") from None
    except OSError as exc:  # ELOOP (symlink loop), EACCES, ENAMETOOLONG, ...
        raise DatasetError(path, f"cannot open {what}: {_os_fault(exc)}") from None
    if not os.path.isfile(path):
        raise DatasetError(path, f"{what} is not a regular file (a folder?)")
    if st.st_size > max_bytes:
        raise DatasetError(path, f"{what} is {st.st_size} bytes, more than the {max_bytes} allowed")
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise DatasetError(path, f"cannot read {what}: {_os_fault(exc)}") from None
    if len(data) > max_bytes:  # grew after stat (or a special file)
        raise DatasetError(path, f"{what} is larger than the {max_bytes} bytes allowed")
    return data


def read_text_bounded(path: str | Path, max_bytes: int = MAX_JSON_BYTES, what: str = "file") -> str:
    """A UTF-8 text file (BOM dropped) of at most ``max_bytes``; faults as for
    :func:`read_bytes_bounded`, plus invalid UTF-8 (with the byte offset)."""
    data = read_bytes_bounded(path, max_bytes, what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DatasetError(
            path, f"{what} is not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from None


def check_nesting(obj: Any, where: str, max_depth: int = MAX_NESTING) -> None:
    """Refuse containers nested deeper than ``max_depth`` (iterative: no recursion limit).

    Shared sub-objects (YAML aliases) are visited once, so a "billion laughs" document costs
    its node count, not its expansion.
    """
    stack: list[tuple[Any, int]] = [(obj, 0)]
    seen: set[int] = set()
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, dict | list | tuple):
            continue
        if id(node) in seen:
            continue
        seen.add(id(node))
        if depth >= max_depth:
            raise DatasetError(where, f"nested deeper than {max_depth} levels")
        children = node.values() if isinstance(node, dict) else node
        stack.extend((c, depth + 1) for c in children)


def load_json_bounded(
    path: str | Path,
    max_bytes: int = MAX_JSON_BYTES,
    max_depth: int = MAX_NESTING,
    what: str = "file",
) -> Any:
    """Parse a JSON file within size and nesting limits; every fault names the file."""
    text = read_text_bounded(path, max_bytes, what)
    return parse_json_text(text, str(path), max_depth)


def parse_json_text(text: str, where: str, max_depth: int = MAX_NESTING) -> Any:
    """:func:`json.loads` with line/column in the message, and the nesting limit."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DatasetError(
            where, f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    except RecursionError:
        # The C scanner guards its recursion with the interpreter's limit (~1000 levels).
        raise DatasetError(where, f"JSON nested deeper than {max_depth} levels") from None
    check_nesting(value, where, max_depth)
    return value

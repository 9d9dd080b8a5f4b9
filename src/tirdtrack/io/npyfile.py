""".npy / .npz reading that checks the header against the bytes before allocating anything.

``numpy.load`` trusts the header: a 100-byte file claiming shape ``(10**12,)`` asks for terabytes
(``MemoryError``), an ``.npz`` with a damaged central directory raises ``BadZipFile``, a flipped
header byte raises one of several types, and string, complex, datetime or structured arrays
load without complaint. Here the header is parsed with :mod:`numpy.lib.format`, the dtype is
checked against the kinds the caller accepts, and the size the header implies must equal the
bytes the file (or zip member) really holds, before the data is read; every fault is a
:class:`~tirdtrack.io.DatasetError` naming the file (and the array).
"""

from __future__ import annotations

import math
import struct
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import IO

import numpy as np
from numpy.lib import format as npformat

from . import DatasetError

__all__ = ["NUMERIC_KINDS", "read_npy_checked", "read_npz_checked"]

#: dtype kinds of plain numeric arrays: bool, signed / unsigned integer, float.
NUMERIC_KINDS = "biuf"
#: default limit of one array (and of an .npz in total), bytes.
MAX_ARRAY_BYTES = 1 << 30


def _dtype_fault(dtype: np.dtype, kinds: str, structured: bool) -> str | None:
    if dtype.hasobject:
        return "holds Python objects (pickled data is never loaded)"
    if dtype.names:
        if not structured:
            return f"is a structured array ({dtype}); a plain numeric array is expected"
        for name in dtype.names:
            sub = dtype.fields[name][0]  # type: ignore[index]
            if sub.names or sub.kind not in kinds or sub.shape:
                return f"field {name!r} has dtype {sub}; plain numbers are expected"
        return None
    if dtype.kind not in kinds or dtype.shape:
        return f"has dtype {dtype}; expected {'/'.join(_KIND_NAMES[k] for k in kinds)}"
    return None


_KIND_NAMES = {"b": "bool", "i": "int", "u": "uint", "f": "float", "c": "complex"}


def _read_array(
    f: IO[bytes], size: int, where: str, kinds: str, structured: bool, max_bytes: int
) -> np.ndarray:
    """Parse one .npy stream of ``size`` bytes; raises DatasetError(where, ...)."""
    try:
        version = npformat.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = npformat.read_array_header_1_0(f)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = npformat.read_array_header_2_0(f)
        else:
            raise ValueError(f"unknown .npy format version {version}")
    except (
        ValueError,
        TypeError,
        SyntaxError,
        EOFError,
        OverflowError,
        tokenize.TokenError,  # numpy tokenizes the header's dict literal
        RecursionError,
        MemoryError,  # a deeply nested literal overflows the parser's stack
    ) as exc:
        raise DatasetError(where, f"not a valid .npy array header ({exc})") from None
    fault = _dtype_fault(dtype, kinds, structured)
    if fault is not None:
        raise DatasetError(where, f"array {fault}")
    if any(not isinstance(d, int) or d < 0 for d in shape):
        raise DatasetError(where, f"header shape {shape} is not a shape")
    count = math.prod(shape)
    nbytes = count * dtype.itemsize
    header_end = f.tell()
    if nbytes > max_bytes:
        raise DatasetError(
            where, f"header claims shape {shape} ({nbytes} bytes, over the {max_bytes} allowed)"
        )
    if header_end + nbytes != size:
        raise DatasetError(
            where,
            f"header claims shape {shape} {dtype} ({nbytes} bytes of data) but the file holds "
            f"{size - header_end} bytes after its header (truncated or a header lie)",
        )
    data = f.read(nbytes)
    if len(data) != nbytes:
        raise DatasetError(where, f"truncated: {len(data)} of {nbytes} data bytes")
    arr = np.frombuffer(data, dtype=dtype, count=count)
    return arr.reshape(shape, order="F" if fortran else "C").copy()


def read_npy_checked(
    path: str | Path,
    kinds: str = NUMERIC_KINDS,
    structured: bool = False,
    max_bytes: int = MAX_ARRAY_BYTES,
) -> np.ndarray:
    """One ``.npy`` file as a numeric array, header checked against the file size first.

    Args:
        kinds: accepted dtype kinds (:data:`NUMERIC_KINDS`).
        structured: also accept structured arrays whose fields are all of ``kinds``.
        max_bytes: the largest array accepted.

    Raises:
        DatasetError: missing / unreadable / empty file, a bad header, a dtype outside ``kinds``,
            a header shape the bytes do not hold; the message names the file.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            if size == 0:
                raise DatasetError(path, "empty file (0 bytes), not a .npy array")
            return _read_array(f, size, str(path), kinds, structured, max_bytes)
    except FileNotFoundError:
        raise DatasetError(path, "file not found") from None
    except IsADirectoryError:
        raise DatasetError(path, "is a folder, not a .npy file") from None
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror or exc}") from None


def read_npz_checked(
    path: str | Path, kinds: str = NUMERIC_KINDS, max_bytes: int = MAX_ARRAY_BYTES
) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` (``numpy.savez`` layout), each checked as :func:`read_npy_checked`.

    ``max_bytes`` bounds the total of all arrays. Raises DatasetError naming the file and array.
    """
    path = Path(path)
    out: dict[str, np.ndarray] = {}
    total = 0
    try:
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                where = f"{path}: array {info.filename!r}"
                if not info.filename.endswith(".npy") or info.is_dir():
                    raise DatasetError(where, "is not a .npy member (not an numpy.savez file)")
                key = info.filename[: -len(".npy")]
                if key in out:
                    raise DatasetError(where, "appears twice")
                total += info.file_size
                if total > max_bytes:
                    raise DatasetError(path, f"arrays exceed the {max_bytes} bytes allowed")
                with z.open(info) as f:
                    out[key] = _read_array(f, info.file_size, where, kinds, False, max_bytes)
    except DatasetError:
        raise
    except FileNotFoundError:
        raise DatasetError(path, "file not found") from None
    except IsADirectoryError:
        raise DatasetError(path, "is a folder, not an .npz file") from None
    except (
        zipfile.BadZipFile,
        zipfile.LargeZipFile,
        NotImplementedError,
        EOFError,
        zlib.error,
        struct.error,
    ) as exc:
        # BadZipFile also covers a CRC mismatch found while reading a member.
        raise DatasetError(path, f"not a readable .npz ({exc})") from None
    except OSError as exc:
        raise DatasetError(path, f"cannot read .npz: {exc.strerror or exc}") from None
    except (ValueError, RuntimeError) as exc:
        raise DatasetError(path, f"not a readable .npz ({exc})") from None
    return out

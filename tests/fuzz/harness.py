"""The fuzz harness: mutations of valid files, and the one rule every reader must keep.

An input may be **accepted** (the reader returns) or refused with a **clean error**: a
``ValueError`` (``DatasetError`` is one) or ``FileNotFoundError`` whose message is one line and
names the file. Anything else — another exception type, a message without the file, a
multi-line message, a hang — is a **crash** and fails the test. Outcomes are counted per reader
(:data:`COUNTS`); ``conftest.py`` prints them and, with ``TIRDTRACK_FUZZ_REPORT=path``, writes
them as JSON (the table in ``docs/robustness.md`` comes from ``make fuzz``).

Budget: ``TIRDTRACK_FUZZ_EXAMPLES`` inputs per test (default :data:`CI_EXAMPLES`); the seed is
fixed (``derandomize``), so a run is reproducible and CI stays well under a minute.
"""

from __future__ import annotations

import json
import os
import signal
import struct
import zlib
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: inputs per fuzz test in CI; ``make fuzz`` raises it through the environment.
CI_EXAMPLES = 30
EXAMPLES = int(os.environ.get("TIRDTRACK_FUZZ_EXAMPLES", CI_EXAMPLES))
#: a reader still busy after this many seconds on one small input is hung.
HANG_S = 30

#: reader → outcome → count, over the session
COUNTS: dict[str, Counter[str]] = defaultdict(Counter)

FUZZ = settings(
    max_examples=EXAMPLES,
    derandomize=True,  # fixed seed: the same inputs every run
    database=None,  # nothing written outside the temporary folders
    deadline=None,  # timing is not asserted; hangs are caught by the alarm below
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


class CrashError(AssertionError):
    """An outcome other than acceptance or a clean error."""


@contextmanager
def _alarm(seconds: int) -> Iterator[None]:
    def fire(signum: int, frame: Any) -> None:
        raise TimeoutError(f"no result after {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def check(reader: str, call: Callable[[], object], names: tuple[str | Path, ...]) -> str:
    """Run ``call`` and classify it; raise :class:`CrashError` unless accepted or a clean error.

    ``names``: the file (or folder) paths of which the error message must contain one.
    """
    try:
        with _alarm(HANG_S):
            call()
    except TimeoutError as exc:
        COUNTS[reader]["crash"] += 1
        raise CrashError(f"{reader}: hang ({exc})") from exc
    except (ValueError, FileNotFoundError) as exc:
        msg = str(exc)
        wanted = [str(n) for n in names]
        if "\n" in msg or not any(n in msg for n in wanted):
            COUNTS[reader]["crash"] += 1
            raise CrashError(
                f"{reader}: {type(exc).__name__} does not name the file in one line "
                f"(expected one of {wanted}): {msg!r}"
            ) from exc
        COUNTS[reader]["clean error"] += 1
        return "clean error"
    except Exception as exc:
        COUNTS[reader]["crash"] += 1
        raise CrashError(f"{reader}: {type(exc).__name__}: {exc}") from exc
    COUNTS[reader]["accepted"] += 1
    return "accepted"


# -- byte mutations ----------------------------------------------------------------------------
_POS = st.integers(0, 1 << 20)
MUTATION = st.one_of(
    st.tuples(st.just("flip"), _POS, st.integers(0, 7)),
    st.tuples(st.just("set"), _POS, st.integers(0, 255)),
    st.tuples(st.just("truncate"), _POS),
    st.tuples(st.just("insert"), _POS, st.binary(min_size=1, max_size=8)),
    st.tuples(st.just("delete"), _POS, st.integers(1, 32)),
    st.tuples(st.just("repeat"), _POS, st.integers(1, 64)),
)
MUTATIONS = st.lists(MUTATION, min_size=1, max_size=4)


def mutate(data: bytes, ops: list[tuple[Any, ...]]) -> bytes:
    """Apply byte-level ``ops`` (bit flips, byte sets, truncation, insertion, deletion,
    repetition); positions wrap around the current length."""
    b = bytearray(data)
    for op in ops:
        n = len(b)
        kind, pos = op[0], op[1] % (n + 1)
        if kind == "flip" and n:
            b[pos % n] ^= 1 << op[2]
        elif kind == "set" and n:
            b[pos % n] = op[2]
        elif kind == "truncate":
            del b[pos:]
        elif kind == "insert":
            b[pos:pos] = op[2]
        elif kind == "delete":
            del b[pos : pos + op[2]]
        elif kind == "repeat" and n:
            b[pos:pos] = b[pos : pos + 16] * op[2]
    return bytes(b)


# -- value swaps for JSON / YAML documents -------------------------------------------------------
HOSTILE = st.one_of(
    st.sampled_from(
        [
            None,
            True,
            False,
            0,
            -1,
            -25,
            256.5,
            "256",
            "",
            "../../x",
            "sub/dir",
            "x" * 300,
            [],
            {},
            [1, "a"],
            {"a": {"b": None}},
            1e308,
            -1e308,
            1e-320,
            2**70,
            -(2**70),
            float("nan"),
            float("inf"),
        ]
    ),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.integers(1, 200).map(lambda d: json.loads("[" * d + "]" * d)),
)


def paths_of(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of a JSON-like document (containers and leaves)."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths_of(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:4]):
            out += paths_of(v, (*prefix, i))
    return out


def swap(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    """A copy of ``doc`` with the value at ``path`` replaced (``()`` replaces the document)."""
    if not path:
        return value
    doc = json.loads(json.dumps(doc))
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return doc


def drop(doc: Any, path: tuple[Any, ...]) -> Any:
    """A copy of ``doc`` without the key at ``path``."""
    doc = json.loads(json.dumps(doc))
    if not path:
        return doc
    node = doc
    for k in path[:-1]:
        node = node[k]
    del node[path[-1]]
    return doc


# -- PNG chunks ----------------------------------------------------------------------------------
def png_with_header(data: bytes, width: int, height: int, bit_depth: int, color: int) -> bytes:
    """``data`` (a PNG) with its IHDR rewritten (CRC recomputed: a lie, not a corruption)."""
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    return (
        data[:8] + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk)) + data[33:]
    )


def write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path

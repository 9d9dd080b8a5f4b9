"""``meta.json``: the schema-versioned description of one sequence folder.

The file holds every :class:`~tirdtrack.core.sequence.SequenceMeta` field plus two file-level keys
(``modalities``: which image folders exist; ``per_frame``: the per-frame array file and its arrays).
Floats are written by :mod:`json` as the shortest string that parses back to the same double, so
a write/read cycle is exact. Unknown keys are rejected with the nearest valid names, as config
files are: a misspelt ``"fsp"`` must not silently fall back to the default fps. The full schema is
in ``docs/dataset-format.md``.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.depth import DEPTH_SCALE_M
from tirdtrack.core.errors import MAX_JSON_BYTES, MAX_NESTING, load_json_bounded
from tirdtrack.core.sequence import MODALITIES, SCHEMA_VERSION, SequenceMeta, TirEncoding
from tirdtrack.core.transforms import RigidTransform

from . import DatasetError

__all__ = [
    "META_FILE",
    "PER_FRAME_FILE",
    "MetaFile",
    "meta_from_dict",
    "meta_to_dict",
    "read_meta",
    "write_meta",
]

META_FILE = "meta.json"
PER_FRAME_FILE = "per_frame.npz"

_NUMBER = (int, float)
# key → (accepted JSON types, required). ``None`` is accepted where the type tuple lists it.
_SCHEMA: dict[str, tuple[tuple[type, ...], bool]] = {
    "schema_version": ((int,), True),
    "name": ((str,), True),
    "n_frames": ((int,), True),
    "width": ((int,), True),
    "height": ((int,), True),
    "fps": (_NUMBER, False),
    "t_ns": ((list,), False),
    "modalities": ((list,), True),
    "tir": ((dict, type(None)), False),
    "depth_scale_m": (_NUMBER, False),
    "depth_kind": ((str,), False),
    "camera": ((dict, type(None)), False),
    "T_cam_lidar": ((dict, type(None)), False),
    "tags": ((list,), False),
    "attributes": ((dict,), False),
    "provenance": ((dict,), False),
    "extra": ((dict,), False),
    "per_frame": ((dict, type(None)), False),
}
_ARRAY_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,99}$")
_TIR_KEYS = ("bit_depth", "kind", "counts_to_c_gain", "counts_to_c_offset")
_CAMERA_KEYS = ("fx", "fy", "cx", "cy", "width", "height", "dist")


@dataclass(frozen=True)
class MetaFile:
    """The parsed content of a ``meta.json``.

    ``modalities``: image folders the sequence has, in :data:`MODALITIES` order.
    ``per_frame_file``: name of the per-frame array file (``None`` = none);
    ``per_frame_keys``: the arrays it must contain.
    """

    meta: SequenceMeta
    modalities: tuple[str, ...]
    per_frame_file: str | None = None
    per_frame_keys: tuple[str, ...] = field(default=())


def _json_default(obj: Any) -> Any:
    # numpy scalars and arrays often end up in attributes/provenance; store them as plain JSON.
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (tuple, set, frozenset)):
        return list(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def meta_to_dict(meta: SequenceMeta) -> dict[str, Any]:
    """Every ``SequenceMeta`` field as plain JSON values (tuples become lists)."""
    tir = meta.tir
    return {
        "schema_version": int(meta.schema_version),
        "name": meta.name,
        "n_frames": int(meta.n_frames),
        "width": int(meta.width),
        "height": int(meta.height),
        "fps": float(meta.fps),
        "t_ns": [int(t) for t in meta.t_ns],
        "tir": None if tir is None else {k: getattr(tir, k) for k in _TIR_KEYS},
        "depth_scale_m": float(meta.depth_scale_m),
        "depth_kind": meta.depth_kind,
        "camera": None if meta.camera is None else meta.camera.to_dict(),
        "T_cam_lidar": None if meta.T_cam_lidar is None else meta.T_cam_lidar.to_dict(),
        "tags": list(meta.tags),
        "attributes": dict(meta.attributes),
        "provenance": dict(meta.provenance),
        "extra": dict(meta.extra),
    }


def _fail(where: str, what: str) -> DatasetError:
    return DatasetError(f"{where}: {what}")


def _check_keys(where: str, d: Mapping[str, Any], allowed: tuple[str, ...] | list[str]) -> None:
    for key in d:
        if key not in allowed:
            near = difflib.get_close_matches(key, list(allowed), n=3)
            names = near or list(allowed)
            hint = f"; {'did you mean' if near else 'valid keys:'} {', '.join(names)}"
            raise _fail(where, f"unknown key {key!r}{hint}")


def _is_type(value: Any, types: tuple[type, ...]) -> bool:
    # JSON true/false parse as bool, which is an int subclass: never accept them as numbers.
    if isinstance(value, bool):
        return bool in types
    return isinstance(value, types)


#: ``depth_scale_m`` bounds: a micrometre to a metre per PNG unit (1e-320 overflows 1/scale,
#: 1e308 turns every depth into inf).
_DEPTH_SCALE_RANGE = (1e-6, 1.0)
_INT64 = (-(1 << 63), (1 << 63) - 1)


def _number(where: str, key: str, value: Any, null: bool = False) -> float | None:
    """A finite JSON number (not bool; ``None`` where ``null``), else a DatasetError."""
    if value is None and null:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "number or null" if null else "number"
        raise _fail(where, f"key {key!r} must be a {kind}, got {value!r}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise _fail(where, f"key {key!r} must be finite, got {value!r}")
    return x


def _tir_from_dict(where: str, tir: Any) -> TirEncoding:
    _check_keys(f"{where}: 'tir'", tir, _TIR_KEYS)
    bits = tir.get("bit_depth", 16)
    if isinstance(bits, bool) or not isinstance(bits, int):
        raise _fail(where, f"key 'tir.bit_depth' must be 8 or 16, got {bits!r}")
    kind = tir.get("kind", "raw")
    if not isinstance(kind, str):
        raise _fail(where, f"key 'tir.kind' must be 'raw' or 'agc', got {kind!r}")
    gain = _number(where, "tir.counts_to_c_gain", tir.get("counts_to_c_gain"), null=True)
    offset = _number(where, "tir.counts_to_c_offset", tir.get("counts_to_c_offset"), null=True)
    return TirEncoding(bits, kind, gain, offset)


def _camera_from_dict(where: str, cam: Any) -> PinholeCamera:
    _check_keys(f"{where}: 'camera'", cam, _CAMERA_KEYS)
    missing = [k for k in _CAMERA_KEYS[:-1] if k not in cam]
    if missing:
        raise _fail(where, f"'camera' lacks {', '.join(missing)}")
    values = {k: _number(where, f"camera.{k}", cam[k]) for k in ("fx", "fy", "cx", "cy")}
    for k in ("width", "height"):
        if isinstance(cam[k], bool) or not isinstance(cam[k], int):
            raise _fail(where, f"key 'camera.{k}' must be an integer, got {cam[k]!r}")
    dist = cam.get("dist", [])
    if not isinstance(dist, list) or len(dist) > 5:
        raise _fail(where, f"key 'camera.dist' must be a list of at most 5 numbers, got {dist!r}")
    coeffs = tuple(_number(where, "camera.dist", v) or 0.0 for v in dist)
    return PinholeCamera(
        values["fx"] or 0.0,
        values["fy"] or 0.0,
        values["cx"] or 0.0,
        values["cy"] or 0.0,
        cam["width"],
        cam["height"],
        coeffs,
    )


def meta_from_dict(d: Mapping[str, Any], where: str = META_FILE) -> SequenceMeta:
    """Inverse of :func:`meta_to_dict`; ``where`` prefixes error messages (usually the file)."""
    fields = {k: v for k, v in d.items() if k not in ("modalities", "per_frame")}
    _check_keys(where, fields, [k for k in _SCHEMA if k not in ("modalities", "per_frame")])
    for key, (types, required) in _SCHEMA.items():
        if key in ("modalities", "per_frame"):
            continue
        if key not in fields:
            if required:
                raise _fail(where, f"missing key {key!r}")
            continue
        if not _is_type(fields[key], types):
            names = "/".join("null" if t is type(None) else t.__name__ for t in types)
            raise _fail(where, f"key {key!r} must be {names}, got {fields[key]!r}")
    version = fields["schema_version"]
    # A newer file may carry meaning this reader would silently drop: refuse rather than guess.
    if version > SCHEMA_VERSION or version < 1:
        raise _fail(
            where, f"schema_version {version} not supported (this reader knows 1..{SCHEMA_VERSION})"
        )
    for key in ("n_frames", "width", "height"):
        if fields[key] < (0 if key == "n_frames" else 1):
            raise _fail(where, f"key {key!r} must be positive, got {fields[key]}")
    # Python's json parses integers exactly at any size, so ns stamps beyond 2**53 survive.
    t_ns = fields.get("t_ns", [])
    if not all(isinstance(t, int) and not isinstance(t, bool) for t in t_ns):
        raise _fail(where, "key 't_ns' must be a list of integer nanoseconds")
    if t_ns and not (_INT64[0] <= min(t_ns) and max(t_ns) <= _INT64[1]):
        raise _fail(where, "key 't_ns' holds a value outside the int64 range of nanoseconds")
    steps = np.diff(np.asarray(t_ns, dtype=np.int64)) if len(t_ns) > 1 else np.zeros(0)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0])
        raise _fail(
            where,
            f"key 't_ns' must increase strictly: frame {i + 1} ({t_ns[i + 1]}) is not after "
            f"frame {i} ({t_ns[i]})",
        )
    if not all(isinstance(t, str) for t in fields.get("tags", ())):
        raise _fail(where, "key 'tags' must be a list of strings")
    fps = _number(where, "fps", fields.get("fps", 25.0)) or 0.0
    if fps <= 0:
        raise _fail(where, f"key 'fps' must be > 0, got {fields['fps']!r}")
    scale = _number(where, "depth_scale_m", fields.get("depth_scale_m", DEPTH_SCALE_M)) or 0.0
    if not _DEPTH_SCALE_RANGE[0] <= scale <= _DEPTH_SCALE_RANGE[1]:
        raise _fail(
            where,
            f"key 'depth_scale_m' must be a positive number of metres per unit in "
            f"[{_DEPTH_SCALE_RANGE[0]}, {_DEPTH_SCALE_RANGE[1]}], got {fields['depth_scale_m']!r}",
        )

    kwargs: dict[str, Any] = {
        "name": fields["name"],
        "n_frames": fields["n_frames"],
        "width": fields["width"],
        "height": fields["height"],
        "schema_version": version,
        "t_ns": tuple(t_ns),
        "tags": tuple(fields.get("tags", ())),
    }
    if "fps" in fields:
        kwargs["fps"] = fps
    if "depth_scale_m" in fields:
        kwargs["depth_scale_m"] = scale
    for key in ("depth_kind", "attributes", "provenance", "extra"):
        if key in fields:
            kwargs[key] = fields[key]
    try:
        if "tir" in fields:
            tir = fields["tir"]
            kwargs["tir"] = None if tir is None else _tir_from_dict(where, tir)
        cam = fields.get("camera")
        if cam is not None:
            kwargs["camera"] = _camera_from_dict(where, cam)
        T = fields.get("T_cam_lidar")
        if T is not None:
            _check_keys(f"{where}: 'T_cam_lidar'", T, ("R", "t"))
            if "R" not in T or "t" not in T:
                raise _fail(where, "'T_cam_lidar' needs both 'R' (3x3) and 't' (3)")
            kwargs["T_cam_lidar"] = RigidTransform.from_dict(T)
        return SequenceMeta(**kwargs)
    except DatasetError:
        raise
    except (TypeError, ValueError) as exc:
        raise _fail(where, str(exc)) from None


def read_meta(path: str | Path) -> MetaFile:
    """Parse and validate a ``meta.json`` file.

    Raises:
        DatasetError: missing file, invalid JSON (with line and column), a missing, unknown or
            mistyped key, or values the core types reject; the message names the file.
    """
    path = Path(path)
    d = load_json_bounded(path, MAX_JSON_BYTES, MAX_NESTING)
    if not isinstance(d, dict):
        raise DatasetError(f"{path}: top level must be a JSON object, got {type(d).__name__}")
    where = str(path)
    meta = meta_from_dict(d, where)
    if "modalities" not in d:
        raise _fail(where, "missing key 'modalities'")
    mods = d["modalities"]
    if (
        not isinstance(mods, list)
        or not all(isinstance(m, str) and m in MODALITIES for m in mods)
        or len(set(mods)) != len(mods)
    ):
        raise _fail(
            where, f"'modalities' must be a list of distinct names from {MODALITIES}, got {mods!r}"
        )
    pf = d.get("per_frame")
    pf_file: str | None = None
    pf_keys: tuple[str, ...] = ()
    if pf is not None:
        if not isinstance(pf, dict):
            raise _fail(where, f"'per_frame' must be an object or null, got {pf!r}")
        _check_keys(f"{where}: 'per_frame'", pf, ("file", "arrays"))
        if not isinstance(pf.get("file"), str) or not isinstance(pf.get("arrays"), list):
            raise _fail(where, "'per_frame' needs 'file' (string) and 'arrays' (list of names)")
        pf_file = pf["file"]
        # The per-frame file lives in the sequence folder: a bare .npz name, never a path.
        if (
            "/" in pf_file
            or "\\" in pf_file
            or pf_file.startswith(".")
            or not pf_file.endswith(".npz")
            or len(pf_file) > 255
        ):
            raise _fail(where, f"'per_frame.file' must be a plain .npz file name, got {pf_file!r}")
        if not all(isinstance(k, str) and _ARRAY_NAME_RE.match(k) for k in pf["arrays"]):
            raise _fail(where, "'per_frame.arrays' must be a list of identifier names")
        pf_keys = tuple(pf["arrays"])
    modalities = tuple(m for m in MODALITIES if m in mods)
    return MetaFile(meta, modalities, pf_file, pf_keys)


def write_meta(
    path: str | Path,
    meta: SequenceMeta,
    modalities: tuple[str, ...] | list[str],
    per_frame_keys: tuple[str, ...] | list[str] = (),
) -> Path:
    """Write ``meta.json`` (indented, keys in schema order) and return its path.

    Raises:
        ValueError: a value in ``attributes``/``provenance``/``extra`` is not JSON-serialisable
            or a float is NaN/inf (JSON has no such numbers).
    """
    path = Path(path)
    d = meta_to_dict(meta)
    d["modalities"] = [m for m in MODALITIES if m in modalities]
    d["per_frame"] = (
        {"file": PER_FRAME_FILE, "arrays": list(per_frame_keys)} if per_frame_keys else None
    )
    try:
        # allow_nan=False: Python would write a bare NaN token that other JSON parsers reject.
        # Indented for reading, but the per-frame timestamps on one line (not N lines).
        t_ns = json.dumps(d.pop("t_ns"))
        text = json.dumps(d, indent=2, allow_nan=False, default=_json_default)
        text = text.replace('\n  "tir": ', f'\n  "t_ns": {t_ns},\n  "tir": ', 1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: meta of {meta.name!r} is not writable as JSON: {exc}") from None
    return atomic_write_text(path, text + "\n")

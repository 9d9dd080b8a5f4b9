"""Typed configuration: frozen dataclasses as schema, YAML files as deltas, ``--set`` overrides.

The dataclasses are the schema and hold every default; a YAML file states only what differs and may
inherit from other files through ``_base_`` (a path or a list of paths, relative to the file that
names them, merged left to right, the file itself last). ``--set a.b=c`` overrides are applied after
all files and coerced by the field annotations, so ``--set train.lr=3e-4`` becomes a float even
though YAML 1.1 reads ``3e-4`` as a string. Unknown keys are rejected with the nearest valid names
and the file (or ``--set``) that introduced them.

The functions here are generic over any dataclass tree; :func:`load_config` defaults to the
project's :class:`~tirdtrack.config.schema.ExperimentConfig`.
"""

from __future__ import annotations

import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .values import (
    ConfigError,
    _build,
    _check_keys,
    _dataclass_in,
    _field_names,
    _hints,
    _unknown_key_message,
    coerce_value,
    config_from_dict,
    config_to_dict,
    merge_config,
    parse_option,
    parse_scalar,
)

__all__ = [
    "ConfigError",
    "apply_overrides",
    "coerce_value",
    "config_from_dict",
    "config_to_dict",
    "dump_config",
    "load_config",
    "load_yaml_tree",
    "merge_config",
    "parse_option",
    "parse_override",
    "parse_scalar",
]

T = TypeVar("T")

BASE_KEY = "_base_"


# -- YAML files with _base_ inheritance ----------------------------------------------------------
def _read_yaml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}:{line} invalid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def _merge_into(
    dst: dict[str, Any],
    src: Mapping[str, Any],
    source: str,
    provenance: dict[tuple[str, ...], str],
    prefix: tuple[str, ...] = (),
) -> None:
    """Deep-merge ``src`` into ``dst``: mappings merge key by key, anything else replaces."""
    for key, value in src.items():
        path = (*prefix, str(key))
        if isinstance(value, Mapping) and isinstance(dst.get(key), dict):
            _merge_into(dst[key], value, source, provenance, path)
        else:
            dst[key] = _plain_copy(value)
            provenance[path] = source


def _plain_copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain_copy(v) for v in value]
    return value


def load_yaml_tree(
    path: str | Path,
    provenance: dict[tuple[str, ...], str] | None = None,
    schema: type | None = None,
    _stack: tuple[Path, ...] = (),
) -> dict[str, Any]:
    """Read ``path`` and its ``_base_`` chain into one merged plain dict.

    Args:
        path: YAML file.
        provenance: filled with ``key path -> file`` for every leaf, for error messages.
        schema: when given, each file's own keys are checked against it, so an unknown key is
            reported with the file that wrote it (not the file at the top of the chain).
    """
    file = Path(path).resolve()
    if file in _stack:
        chain = " -> ".join(str(p) for p in (*_stack, file))
        raise ConfigError(f"{file}: _base_ cycle: {chain}")
    prov = provenance if provenance is not None else {}
    data = _read_yaml(file)
    bases = data.pop(BASE_KEY, [])
    if isinstance(bases, str):
        bases = [bases]
    if not isinstance(bases, list) or not all(isinstance(b, str) for b in bases):
        raise ConfigError(f"{file}: {BASE_KEY} must be a path or a list of paths")
    if schema is not None:
        _check_keys(schema, data, str(file))
    merged: dict[str, Any] = {}
    for base in bases:
        base_path = (file.parent / base).resolve()
        if not base_path.is_file():
            raise FileNotFoundError(f"{file}: {BASE_KEY} file not found: {base} ({base_path})")
        _merge_into(merged, load_yaml_tree(base_path, prov, schema, (*_stack, file)), "", {})
        # provenance of the base's leaves was recorded by the recursive call itself
    _merge_into(merged, data, str(file), prov)
    return merged


def dump_config(cfg: Any) -> str:
    """The fully resolved config as YAML; loading it back gives an equal config."""
    return yaml.safe_dump(config_to_dict(cfg), sort_keys=False, default_flow_style=None)


# -- overrides ------------------------------------------------------------------------------------
def parse_override(text: str) -> tuple[tuple[str, ...], str]:
    """``"a.b=c"`` → ``(("a", "b"), "c")``; the value stays a raw string until coerced."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text!r}: expected KEY.PATH=VALUE")
    return tuple(key.split(".")), value


def _resolve_annotation(cls: type, path: tuple[str, ...], text: str) -> Any:
    """The annotation at dotted ``path`` of schema ``cls``; unknown parts fail with suggestions."""
    annotation: Any = cls
    for depth, part in enumerate(path):
        sub = _dataclass_in(annotation)
        if sub is None:
            done = ".".join(path[:depth])
            raise ConfigError(f"--set {text!r}: {done!r} is a value, not a section")
        names = _field_names(sub)
        if part not in names:
            where = f"--set {text!r}: in {'.'.join(path[:depth]) or '<top>'}"
            raise ConfigError(_unknown_key_message(part, names, where))
        annotation = _hints(sub)[part]
    return annotation


def apply_overrides(
    cls: type,
    data: dict[str, Any],
    overrides: Iterable[str],
    provenance: dict[tuple[str, ...], str] | None = None,
) -> dict[str, Any]:
    """Apply ``--set`` strings to the plain dict ``data`` (in place and returned).

    Each value is coerced by the schema annotation at its key path right away, so a bad value is
    reported with the ``--set`` text that carried it.
    """
    for text in overrides:
        path, raw = parse_override(text)
        annotation = _resolve_annotation(cls, path, text)
        value = config_to_dict(coerce_value(raw, annotation, f"--set {text!r}"))
        node = data
        for part in path[:-1]:
            child = node.get(part)
            if not isinstance(child, dict):
                child = {}
                node[part] = child
            node = child
        node[path[-1]] = value
        if provenance is not None:
            provenance[path] = f"--set {text}"
    return data


def load_config(
    path: str | Path,
    overrides: Iterable[str] = (),
    schema: type[T] | None = None,
) -> T:
    """Load a YAML config (with its ``_base_`` chain) plus ``--set`` overrides into ``schema``.

    Args:
        path: the experiment YAML.
        overrides: ``"a.b=c"`` strings, applied in order after all files.
        schema: the root dataclass; default :class:`tirdtrack.config.ExperimentConfig`.

    Raises:
        FileNotFoundError: a file or one of its bases is missing.
        ConfigError: invalid YAML, unknown key (with nearest names and the file), or a value of the
            wrong type (with the key path and the file or ``--set`` that gave it).
    """
    if schema is None:
        from .schema import ExperimentConfig

        schema = typing.cast("type[T]", ExperimentConfig)
    provenance: dict[tuple[str, ...], str] = {}
    data = load_yaml_tree(path, provenance, schema)
    apply_overrides(schema, data, overrides, provenance)
    try:
        return _build(schema, data, "")
    except ConfigError as exc:
        raise ConfigError(f"{_blame(str(exc), provenance, path)}: {exc}") from exc


def _blame(message: str, provenance: Mapping[tuple[str, ...], str], default: str | Path) -> str:
    """The file (or --set) that wrote the key a message starts with; ``default`` otherwise."""
    key = message.split(":", 1)[0].split("[", 1)[0].lstrip(".")
    path = tuple(key.split("."))
    while path:
        if provenance.get(path):
            return provenance[path]
        path = path[:-1]
    return str(default)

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

import dataclasses
import difflib
import enum
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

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

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}
_NONE = {"none", "null", "~", ""}


class ConfigError(ValueError):
    """A configuration file or override is invalid; the message names the source and the key."""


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


# -- schema introspection ------------------------------------------------------------------------
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _field_names(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def _unknown_key_message(key: str, valid: list[str], where: str) -> str:
    near = difflib.get_close_matches(key, valid, n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(repr(n) for n in near)}?" if near else ""
    return f"{where}: unknown key {key!r}{hint} (valid: {', '.join(valid)})"


def _dataclass_in(annotation: Any) -> type | None:
    """The dataclass type inside ``annotation`` (``X``, ``X | None``), if there is one."""
    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        return annotation
    if _is_union(annotation):
        for arg in typing.get_args(annotation):
            if dataclasses.is_dataclass(arg) and isinstance(arg, type):
                return arg
    return None


def _check_keys(cls: type, data: Mapping[str, Any], source: str, prefix: str = "") -> None:
    hints = _hints(cls)
    names = _field_names(cls)
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in names:
            raise ConfigError(
                _unknown_key_message(str(key), names, f"{source}: {prefix.rstrip('.') or '<top>'}")
            )
        sub = _dataclass_in(hints[key])
        if sub is not None and isinstance(value, Mapping):
            _check_keys(sub, value, source, f"{dotted}.")


def _is_union(annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    return origin is typing.Union or origin is types.UnionType


# -- coercion -------------------------------------------------------------------------------------
def _type_name(annotation: Any) -> str:
    return getattr(annotation, "__name__", None) or str(annotation).replace("typing.", "")


def coerce_value(value: Any, annotation: Any, where: str) -> Any:
    """Convert ``value`` (a YAML value or a raw ``--set`` string) to ``annotation``.

    Supports ``int``, ``float``, ``bool``, ``str``, ``X | None``, unions, ``Literal``, ``Enum``,
    ``tuple[X, ...]``, ``tuple[X, Y]``, ``list[X]``, ``dict[K, V]``, nested dataclasses and ``Any``.
    Raises :class:`ConfigError` naming ``where`` when the value does not fit.
    """
    if annotation is Any:
        return value
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)

    if _is_union(annotation):
        if type(None) in args and (
            value is None or (isinstance(value, str) and value.lower() in _NONE)
        ):
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return coerce_value(value, arg, where)
            except ConfigError:
                continue
        raise ConfigError(f"{where}: {value!r} fits none of {_type_name(annotation)}")

    if origin is typing.Literal:
        for choice in args:
            if value == choice or (isinstance(value, str) and str(choice) == value):
                return choice
        raise ConfigError(f"{where}: {value!r} is not one of {list(args)}")

    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        for member in annotation:
            if value in (member, member.value, member.name):
                return member
        valid = [m.value for m in annotation]
        raise ConfigError(f"{where}: {value!r} is not one of {valid}")

    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        if isinstance(value, annotation):
            return value
        if isinstance(value, str):
            value = _parse_yaml_scalar(value, where)
        if not isinstance(value, Mapping):
            raise ConfigError(
                f"{where}: expected a mapping for {annotation.__name__}, got {value!r}"
            )
        return _build(annotation, value, where)

    if origin in (tuple, list):
        if isinstance(value, str):
            text = value
            value = _parse_yaml_scalar(text, where)
            if not isinstance(value, list):
                # the command line's short form: ``0.5,0.75`` (or one bare item, or empty)
                value = [part.strip() for part in text.split(",") if part.strip()]
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if origin is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise ConfigError(f"{where}: expected {len(args)} items, got {len(value)}")
            items = [
                coerce_value(v, a, f"{where}[{i}]")
                for i, (v, a) in enumerate(zip(value, args, strict=True))
            ]
        else:
            elem = args[0] if args else Any
            items = [coerce_value(v, elem, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items

    if origin is dict or annotation is dict:
        if isinstance(value, str):
            value = _parse_yaml_scalar(value, where)
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        kt, vt = args if args else (Any, Any)
        return {
            coerce_value(k, kt, f"{where}.{k}"): coerce_value(v, vt, f"{where}.{k}")
            for k, v in value.items()
        }

    if annotation is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in _TRUE | _FALSE:
            return value.lower() in _TRUE
        raise ConfigError(f"{where}: expected a bool, got {value!r}")

    if annotation is int:
        if isinstance(value, bool):
            raise ConfigError(f"{where}: expected an int, got {value!r}")
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, str):
            try:
                return int(value.strip().replace("_", ""))
            except ValueError:
                pass
        raise ConfigError(f"{where}: expected an int, got {value!r}")

    if annotation is float:
        if isinstance(value, bool):
            raise ConfigError(f"{where}: expected a float, got {value!r}")
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value.strip())
            except ValueError:
                pass
        raise ConfigError(f"{where}: expected a float, got {value!r}")

    if annotation is str:
        if isinstance(value, str):
            return value
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        raise ConfigError(f"{where}: expected a string, got {value!r}")

    if isinstance(annotation, type):
        if isinstance(value, annotation):
            return value
        raise ConfigError(f"{where}: expected {annotation.__name__}, got {value!r}")
    raise ConfigError(f"{where}: unsupported annotation {annotation!r}")


def parse_scalar(text: str) -> Any:
    """An untyped command-line value read as YAML: ``25`` → int, ``true`` → bool, ``null`` →
    None, ``[1, 2]`` → list, anything else a string; a string that reads as a float (``1e-3``,
    which YAML 1.1 leaves a string) becomes that float. Typed settings go through
    :func:`coerce_value` instead, which these values still pass through where a schema exists."""
    if not text.strip():
        return text
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def parse_option(text: str, flag: str = "--opt") -> tuple[str, Any]:
    """``"key=value"`` → ``("key", parse_scalar("value"))``; the value of options whose
    receiver has no schema (baseline trackers, live outputs).

    Raises:
        ConfigError: no ``=`` or an empty key, naming ``flag`` and the text.
    """
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"{flag} {text!r}: expected KEY=VALUE")
    return key.strip(), parse_scalar(raw)


def merge_config(cls: type[T], *layers: Any, where: str = "") -> T:
    """The one settings merge: ``cls`` defaults < ``layers[0]`` < ``layers[1]`` < ….

    Each layer is ``None`` (skipped), an instance of ``cls`` (it replaces everything before
    it: a resolved config states every field) or a partial mapping of field → value (raw
    strings from the command line, YAML or JSON values), coerced by the annotations.

    Raises:
        ConfigError: an unknown key (with the nearest names) or a bad value, prefixed ``where``.
    """
    data: dict[str, Any] = {}
    for layer in layers:
        if layer is None:
            continue
        if isinstance(layer, cls):
            data = config_to_dict(layer)
        elif isinstance(layer, Mapping):
            data.update(layer)
        else:
            raise ConfigError(f"{where or cls.__name__}: cannot merge {type(layer).__name__}")
    return config_from_dict(cls, data, where)


def _parse_yaml_scalar(text: str, where: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: cannot parse {text!r}: {exc}") from exc


def _build(cls: type[T], data: Mapping[str, Any], where: str) -> T:
    hints = _hints(cls)
    names = _field_names(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise ConfigError(_unknown_key_message(str(key), names, where))
        kwargs[key] = coerce_value(value, hints[key], f"{where}.{key}" if where else key)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from exc
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{where or cls.__name__}: {exc}") from exc


def config_from_dict(cls: type[T], data: Mapping[str, Any], source: str = "") -> T:
    """Build the dataclass ``cls`` from a plain (possibly partial) nested dict.

    Missing keys take the dataclass defaults; values are coerced by annotation. ``source`` (a file
    name) prefixes error messages.
    """
    try:
        return _build(cls, data, "")
    except ConfigError as exc:
        if not source:
            raise
        text = str(exc)
        raise ConfigError(f"{source}{text if text.startswith(':') else ': ' + text}") from exc


def config_to_dict(cfg: Any) -> Any:
    """Plain nested dict/list/scalar form of a dataclass tree (tuples → lists, enums → values)."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: config_to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, enum.Enum):
        return cfg.value
    if isinstance(cfg, (list, tuple)):
        return [config_to_dict(v) for v in cfg]
    if isinstance(cfg, Mapping):
        return {str(k): config_to_dict(v) for k, v in cfg.items()}
    if isinstance(cfg, Path):
        return str(cfg)
    return cfg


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

"""Typed values: the one coercion every setting goes through, and building dataclasses from it.

:func:`coerce_value` converts a YAML value, a raw ``--set``/``--opt`` string or a JSON value to a
field's annotation (bool/int/float/str/``None``/``Literal``/``Enum``/tuples and lists — also as
``a,b`` — dicts and nested dataclasses); :func:`config_from_dict` builds a dataclass tree with it,
:func:`merge_config` layers partial settings over a dataclass's defaults. ``loader.py`` (YAML files,
``--set``), ``model.py`` (model configs from checkpoints), ``schema.py`` (tracker settings) and the
evaluation protocol use these; this module imports nothing else of the package, so none of them
import each other through it.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

__all__ = [
    "ConfigError",
    "coerce_value",
    "config_from_dict",
    "config_to_dict",
    "merge_config",
    "parse_option",
    "parse_scalar",
]

T = TypeVar("T")

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}
_NONE = {"none", "null", "~", ""}


class ConfigError(ValueError):
    """A configuration file or override is invalid; the message names the source and the key."""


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

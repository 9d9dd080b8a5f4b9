"""Argument types shared by the subcommands (``--opt KEY=VALUE``)."""

from __future__ import annotations

import argparse
from typing import Any

from tirdtrack.config.values import ConfigError, parse_option

__all__ = ["key_value"]


def key_value(text: str) -> tuple[str, Any]:
    """argparse ``type=`` for ``KEY=VALUE`` options: the value read by
    :func:`tirdtrack.config.values.parse_scalar` (YAML-typed), the one untyped reading; a
    receiver with a schema (the net tracker's ``TrackConfig``) coerces it again by annotation."""
    try:
        return parse_option(text)
    except ConfigError:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}") from None

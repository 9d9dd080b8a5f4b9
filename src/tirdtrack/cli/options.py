"""Argument types shared by the subcommands (``--opt KEY=VALUE``)."""

from __future__ import annotations

import argparse
from typing import Any

from tirdtrack.config.values import ConfigError, parse_option
from tirdtrack.core.depth import MAX_STORABLE_RANGE_M
from tirdtrack.core.lidar import VLP16

__all__ = ["key_value"]


def key_value(text: str) -> tuple[str, Any]:
    """argparse ``type=`` for ``KEY=VALUE`` options: the value read by
    :func:`tirdtrack.config.values.parse_scalar` (YAML-typed), the one untyped reading; a
    receiver with a schema (the net tracker's ``TrackConfig``) coerces it again by annotation."""
    try:
        return parse_option(text)
    except ConfigError:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}") from None


def add_lidar_range_options(p: argparse.ArgumentParser) -> None:
    """``--no-parallax-filter``, ``--min-range``, ``--max-range``: the cloud → depth options that
    ``tirdtrack depth`` and ``tirdtrack convert`` share (defaults from the VLP-16 spec and the
    dataset's uint16-mm range)."""
    p.add_argument("--no-parallax-filter", action="store_true", help="keep occluded points")
    p.add_argument(
        "--min-range",
        type=float,
        default=VLP16.min_range_m,
        help=f"LiDAR min range, m (default {VLP16.min_range_m})",
    )
    p.add_argument(
        "--max-range",
        type=float,
        default=MAX_STORABLE_RANGE_M,
        help=f"LiDAR max range, m (<= {MAX_STORABLE_RANGE_M:g})",
    )

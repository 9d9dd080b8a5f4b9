"""Calibration data for static int8 quantisation of an ONNX export: the tracker's real feeds.

Apart from ``onnx_backend.py`` because it runs the tracker over sequences (``runner``), and the
runner builds trackers through the registry, which loads the ONNX backend: one module per side
keeps that chain free of cycles.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .onnx_backend import load_onnx_model

__all__ = ["record_feeds"]


def record_feeds(
    path: str | Path,
    sequences: Any,
    max_search: int = 200,
    track_options: Mapping[str, Any] | None = None,
) -> dict[str, list[dict[str, np.ndarray]]]:
    """Track ``sequences`` with the fp32 export ``path`` and keep the graphs' inputs.

    The calibration set of static int8 quantisation: the crops the tracker really feeds (its own
    crop geometry, encoding and states), at most ``max_search`` search feeds, evenly spaced
    over all frames. ``track_options`` are ``NetTracker`` keyword options
    (default: the export's carried track config).
    """
    from tirdtrack.config import resolve_track_config

    from .net_tracker import NetTracker
    from .runner import track_sequence

    net, cfg, saved = load_onnx_model(path)
    if track_options is None:
        tcfg = resolve_track_config(saved, where=f"{path} (track config)")
    else:
        tcfg = resolve_track_config(track_options, where="track options")
    feeds: dict[str, list[dict[str, np.ndarray]]] = {"template": [], "search": []}

    def keep(name: str, feed: dict[str, np.ndarray]) -> None:
        feeds[name].append({k: v.copy() for k, v in feed.items()})

    net.on_feed = keep
    tracker = NetTracker(net, cfg.encoding, "cpu", tcfg)
    for seq in sequences:
        track_sequence(tracker, seq)
    net.on_feed = None
    search = feeds["search"]
    if len(search) > max_search:
        pick = np.linspace(0, len(search) - 1, max_search).round().astype(int)
        feeds["search"] = [search[i] for i in pick]
    return feeds

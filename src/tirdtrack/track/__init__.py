"""tirdtrack.track: trackers behind one two-method interface, target localisation, the runner.

``Tracker`` (base), ``NetTracker`` (the learned tracker around a ``TrackerNet``), the classical
baselines ``IdentityTracker`` and ``HotBlob``, the registry (``TrackerSpec``, ``build_tracker``)
and the dataset runner (``run_dataset``, ``track_sequence``). Heavy modules load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY: dict[str, str] = {
    "TrackResult": "base",
    "Tracker": "base",
    "IdentityTracker": "baselines",
    "HotBlob": "baselines",
    "NetTracker": "net_tracker",
    "TRACKERS": "registry",
    "TrackerSpec": "registry",
    "build_tracker": "registry",
    "RunSummary": "runner",
    "run_dataset": "runner",
    "track_sequence": "runner",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tirdtrack.track' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value

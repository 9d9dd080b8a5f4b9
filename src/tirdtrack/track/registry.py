"""The tracker registry: ``--tracker identity|hotblob|nanotrack|mil|net`` → a :class:`Tracker`.

A :class:`TrackerSpec` is a plain, picklable description (name, checkpoint, device, options) so the
runner can rebuild the tracker inside each worker process; :func:`build_tracker` is the one map
from a spec to constructor arguments. The registry is filled here, explicitly.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .base import Tracker

__all__ = ["TRACKERS", "TrackerSpec", "build_tracker", "track_options"]


@dataclass(frozen=True)
class TrackerSpec:
    """What to build: ``name`` from :data:`TRACKERS`, a checkpoint for ``net`` (``.pt``,
    ``.safetensors`` or an ONNX export ``.onnx``, run by ONNX Runtime), the device, and keyword
    options for the tracker's constructor (e.g. ``{"threshold": "otsu"}``; ``threads`` sets an ONNX
    session's intra-op threads)."""

    name: str
    checkpoint: str | Path | None = None
    device: str = "cpu"
    options: Mapping[str, Any] = field(default_factory=dict)


def track_options(track_cfg: Any) -> dict[str, Any]:
    """The ``net`` tracker options a :class:`~tirdtrack.config.TrackConfig` sets: every field of
    the section, by name (what a :class:`TrackerSpec` carries to a worker process)."""
    return {f.name: getattr(track_cfg, f.name) for f in fields(track_cfg)}


def _identity(spec: TrackerSpec) -> Tracker:
    from .baselines import IdentityTracker

    return IdentityTracker(**dict(spec.options))


def _hotblob(spec: TrackerSpec) -> Tracker:
    from .baselines import HotBlob

    return HotBlob(**dict(spec.options))


def _nanotrack(spec: TrackerSpec) -> Tracker:
    from .opencv_trackers import NanoTracker

    return NanoTracker(**dict(spec.options))


def _mil(spec: TrackerSpec) -> Tracker:
    from .opencv_trackers import MilTracker

    return MilTracker(**dict(spec.options))


def _net(spec: TrackerSpec) -> Tracker:
    if spec.checkpoint is None:
        raise ValueError("tracker 'net' needs a checkpoint (--model CKPT)")
    path = Path(spec.checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    from tirdtrack.config import resolve_track_config
    from tirdtrack.models import load_checkpoint, load_safetensors
    from tirdtrack.models.checkpoint import read_checkpoint

    from .net_tracker import NetTracker

    # the settings the model carries: a checkpoint's resolved experiment config (its ``track``
    # section, when training saved one) or an export's track config
    carried: Mapping[str, Any] | None = None
    device = spec.device
    if path.suffix == ".onnx":  # an ONNX export: both graphs, model and track config
        from .onnx_backend import load_onnx_model

        threads = spec.options.get("threads")
        net, cfg, carried = load_onnx_model(path, spec.device, threads)
        # the session holds the provider; the tracker's own tensors stay on the CPU
        device = "cpu"
    elif path.suffix == ".safetensors":  # an exported model: weights, model and track config
        from tirdtrack.models.checkpoint import safetensors_track_config

        net, cfg = load_safetensors(path)
        carried = safetensors_track_config(path)
    else:
        full = read_checkpoint(path).get("config")
        if isinstance(full, Mapping) and isinstance(full.get("track"), Mapping):
            carried = full["track"]
        net, cfg = load_checkpoint(path)
    track_cfg = resolve_track_config(carried, where=f"{path} (track config)")
    # the spec's options (--config, --opt) over the carried settings; ``threads`` is the ONNX
    # session's, consumed above
    given = {k: v for k, v in spec.options.items() if k != "threads"}
    if given:
        track_cfg = resolve_track_config(track_cfg, given, where="tracker options")
    return NetTracker(net, cfg.encoding, device, track_cfg)


#: tracker name → builder; ``net`` is the learned tracker (needs ``--model``).
TRACKERS: dict[str, Callable[[TrackerSpec], Tracker]] = {
    "identity": _identity,
    "hotblob": _hotblob,
    "nanotrack": _nanotrack,
    "mil": _mil,
    "net": _net,
}


def build_tracker(spec: TrackerSpec) -> Tracker:
    """Build the tracker ``spec`` names.

    Raises:
        ValueError: an unknown name (the known ones are listed) or bad options.
        FileNotFoundError: a missing checkpoint.
    """
    builder = TRACKERS.get(spec.name)
    if builder is None:
        raise ValueError(f"unknown tracker {spec.name!r}; expected one of {sorted(TRACKERS)}")
    try:
        return builder(spec)
    except TypeError as exc:  # an option the constructor does not take
        raise ValueError(
            f"tracker {spec.name!r}: bad options {dict(spec.options)}: {exc}"
        ) from None

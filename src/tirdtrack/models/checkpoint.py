"""Our checkpoint format: state dict + resolved config + versions, atomic, ``weights_only``-safe.

A checkpoint is a ``torch.save`` of a plain dict::

    {"format": "tirdtrack-checkpoint", "format_version": 1,
     "model_state": {name: Tensor}, "model_config": {...ModelConfig as a plain dict...},
     "config": {...the full resolved experiment config, if one was given...},
     "versions": {"tirdtrack": ..., "torch": ..., "torchvision": ...}, "extra": {...}}

Nothing in it needs code to unpickle, so it loads with ``torch.load(weights_only=True)`` (``extra``
must hold only tensors and plain containers / numbers / strings for that to stay true). It is
written to a temporary file beside the target, fsync'd and renamed, so a crash mid-write never
leaves a half checkpoint under the real name. ``export_safetensors`` writes the weights as
safetensors with the model config as JSON beside it (``<name>.json``) and in the file's metadata.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import os
import pickle
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
import torchvision
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file

from tirdtrack import __version__
from tirdtrack.config.model import ModelConfig, model_config_from_dict, model_config_to_dict

from .build import build_model
from .net import TrackerNet

__all__ = [
    "CHECKPOINT_FORMAT",
    "export_safetensors",
    "load_checkpoint",
    "load_safetensors",
    "read_checkpoint",
    "safetensors_track_config",
    "save_checkpoint",
    "versions",
]

CHECKPOINT_FORMAT = "tirdtrack-checkpoint"
FORMAT_VERSION = 1


def versions() -> dict[str, str]:
    """Versions recorded in every checkpoint."""
    # str(): torch.__version__ is a TorchVersion, which weights_only loading refuses.
    return {
        "tirdtrack": str(__version__),
        "torch": str(torch.__version__),
        "torchvision": str(torchvision.__version__),
    }


def _plain(value: Any) -> Any:
    """A config (dataclass tree) as plain containers (enums → values, paths → str), so the
    checkpoint stays ``weights_only``-loadable; anything else unchanged."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return _plain(value.value)
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def _split_config(cfg: Any) -> tuple[ModelConfig, Any]:
    if isinstance(cfg, ModelConfig):
        return cfg, None
    model_cfg = getattr(cfg, "model", None)
    if not isinstance(model_cfg, ModelConfig):
        raise TypeError(
            f"save_checkpoint: cfg must be a ModelConfig or have a .model ModelConfig, "
            f"got {type(cfg).__name__}"
        )
    return model_cfg, cfg


def _atomic_write(path: Path, write: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    # Same directory as the target, so os.replace is an atomic rename on one filesystem.
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            # The data must be on disk before the rename makes it visible under the real name.
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def save_checkpoint(
    path: str | Path, model: TrackerNet, cfg: Any, extra: Mapping[str, Any] | None = None
) -> Path:
    """Write ``model`` with its config atomically to ``path``.

    Args:
        cfg: the ``ModelConfig`` or a full experiment config with a ``.model`` section (its whole
            resolved tree is stored under ``"config"``).
        extra: plain data to keep (epoch, optimiser state …); must be ``weights_only``-loadable.
    """
    path = Path(path)
    model_cfg, full = _split_config(cfg)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "format_version": FORMAT_VERSION,
        "model_state": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "model_config": model_config_to_dict(model_cfg),
        "config": _plain(full) if full is not None else None,
        "versions": versions(),
        "extra": dict(extra or {}),
    }
    _atomic_write(path, lambda f: torch.save(payload, f))
    return path


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The raw checkpoint dict, loaded with ``weights_only=True``.

    Raises:
        FileNotFoundError: no such file.
        ValueError: truncated / corrupt file, or not a tirdtrack checkpoint (message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, ValueError, zipfile.BadZipFile, OSError) as exc:
        raise ValueError(f"{path}: cannot read checkpoint (truncated or corrupt?): {exc}") from exc
    except pickle.UnpicklingError as exc:  # weights-only refusal of a pickled object
        raise ValueError(f"{path}: not a weights-only checkpoint: {exc}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path}: not a {CHECKPOINT_FORMAT} file (for official STARK files use "
            "load_official_stark)"
        )
    if ckpt.get("format_version", 0) > FORMAT_VERSION:
        raise ValueError(
            f"{path}: checkpoint format_version {ckpt['format_version']} is newer "
            f"than this tirdtrack reads ({FORMAT_VERSION})"
        )
    return ckpt


def _load_state(path: Path, model: TrackerNet, state: Mapping[str, torch.Tensor]) -> None:
    # Checked here (not by load_state_dict) so the message names the file.
    ours = model.state_dict()
    missing = sorted(set(ours) - set(state))
    unexpected = sorted(set(state) - set(ours))
    if missing or unexpected:
        raise ValueError(
            f"{path}: state dict does not match its config: missing {missing[:5]}, "
            f"unexpected {unexpected[:5]}"
        )
    for k, v in state.items():
        if tuple(v.shape) != tuple(ours[k].shape):
            raise ValueError(
                f"{path}: tensor {k!r} has shape {tuple(v.shape)}, the config "
                f"builds {tuple(ours[k].shape)}"
            )
    model.load_state_dict(state, strict=True)


def load_checkpoint(path: str | Path) -> tuple[TrackerNet, ModelConfig]:
    """Rebuild the model from the checkpoint's config and load its weights (eval mode)."""
    path = Path(path)
    ckpt = read_checkpoint(path)
    cfg = model_config_from_dict(ckpt["model_config"], where=f"{path}: model_config")
    model = build_model(cfg)
    _load_state(path, model, ckpt["model_state"])
    return model.eval(), cfg


def export_safetensors(
    path: str | Path,
    model: TrackerNet,
    cfg: ModelConfig,
    track_config: Mapping[str, Any] | None = None,
) -> Path:
    """Write the weights to ``path`` (``.safetensors``) and the model config to ``<stem>.json``.

    The config JSON (and versions) is also stored in the safetensors metadata, so the file alone
    is enough for ``load_safetensors``. ``track_config`` (the training run's ``track`` section:
    thresholds chosen with the model) travels along and is what ``safetensors_track_config``
    returns.
    """
    path = Path(path)
    meta: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "model_config": model_config_to_dict(cfg),
        "versions": versions(),
    }
    if track_config is not None:
        meta["track_config"] = dict(track_config)
    text = json.dumps(meta, indent=2, sort_keys=True)
    # safetensors stores dense, unshared buffers only.
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        save_file(state, str(tmp), metadata={"tirdtrack": text})
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _atomic_write(path.with_suffix(".json"), lambda f: f.write(text.encode() + b"\n"))
    return path


def safetensors_track_config(path: str | Path) -> dict[str, Any] | None:
    """The ``track_config`` an export carries (``<stem>.json``, else the metadata), or None."""
    path = Path(path)
    side = path.with_suffix(".json")
    try:
        if side.is_file():
            text = side.read_text()
        else:
            with safe_open(str(path), framework="pt") as f:
                text = (f.metadata() or {}).get("tirdtrack", "{}")
        found = json.loads(text).get("track_config")
    except (SafetensorError, OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read its tirdtrack metadata: {exc}") from exc
    return dict(found) if isinstance(found, Mapping) else None


def load_safetensors(path: str | Path) -> tuple[TrackerNet, ModelConfig]:
    """Load an ``export_safetensors`` file (config from ``<stem>.json`` if present, else from
    the file's metadata)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"safetensors file not found: {path}")
    try:
        with safe_open(str(path), framework="pt") as f:
            metadata = f.metadata() or {}
        state = load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read safetensors (truncated or corrupt?): {exc}") from exc
    side = path.with_suffix(".json")
    try:
        text = side.read_text() if side.is_file() else metadata["tirdtrack"]
        meta = json.loads(text)
    except (KeyError, json.JSONDecodeError) as exc:
        raise ValueError(
            f"{path}: no tirdtrack model config beside it ({side.name}) or in its metadata: {exc}"
        ) from exc
    cfg = model_config_from_dict(meta["model_config"], where=f"{path}: model_config")
    model = build_model(cfg)
    _load_state(path, model, state)
    return model.eval(), cfg

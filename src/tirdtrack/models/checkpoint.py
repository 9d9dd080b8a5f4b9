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
import hashlib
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
from tirdtrack.core.errors import load_json_bounded, one_line, parse_json_text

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
    "state_sha256",
    "versions",
]

CHECKPOINT_FORMAT = "tirdtrack-checkpoint"
FORMAT_VERSION = 1
#: largest JSON sidecar of a safetensors export (a config with track settings is ~3 KiB).
MAX_SIDECAR_BYTES = 1 << 20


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


def state_sha256(state: Mapping[str, torch.Tensor]) -> str:
    """SHA-256 over a state dict (names, dtypes, shapes and bytes, in name order).

    Recorded at save/export and compared at load, so a flipped bit inside a tensor, which a
    zip or safetensors reader cannot see, is caught instead of silently tracking garbage.
    """
    h = hashlib.sha256()
    for name in sorted(state):
        t = state[name].detach().cpu().contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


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
        "model_state": (state := {k: v.detach().cpu() for k, v in model.state_dict().items()}),
        "state_sha256": state_sha256(state),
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
    except pickle.UnpicklingError as exc:  # weights-only refusal of a pickled object
        raise ValueError(f"{path}: not a weights-only checkpoint: {one_line(str(exc))}") from None
    except (RuntimeError, EOFError, ValueError, zipfile.BadZipFile, OSError) as exc:
        raise ValueError(
            f"{path}: cannot read checkpoint (truncated or corrupt?): {one_line(str(exc))}"
        ) from None
    except Exception as exc:
        raise ValueError(
            f"{path}: cannot read checkpoint ({type(exc).__name__}: {one_line(str(exc))})"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path}: not a {CHECKPOINT_FORMAT} file (for official STARK files use "
            "load_official_stark)"
        )
    version = ckpt.get("format_version", 0)
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise ValueError(
            f"{path}: checkpoint format_version {version!r} is not one this tirdtrack reads "
            f"(1..{FORMAT_VERSION})"
        )
    _check_state(path, ckpt.get("model_state"), ckpt.get("state_sha256"))
    if not isinstance(ckpt.get("model_config"), Mapping):
        raise ValueError(f"{path}: checkpoint lacks 'model_config' (a mapping of the model config)")
    return ckpt


def _check_state(path: Path, state: Any, digest: Any = None) -> None:
    """A state dict of finite tensors, matching its recorded checksum where there is one."""
    if not isinstance(state, Mapping) or not state:
        raise ValueError(f"{path}: checkpoint lacks 'model_state' (a mapping of tensors)")
    for k, v in state.items():
        if not isinstance(v, torch.Tensor):
            raise ValueError(f"{path}: model_state[{k!r}] is {type(v).__name__}, not a tensor")
        # NaN/inf weights load silently and make the tracker output garbage: refuse at load.
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            bad = int((~torch.isfinite(v)).sum())
            raise ValueError(f"{path}: tensor {k!r} holds {bad} NaN/inf values")
    if digest is not None and digest != state_sha256(state):
        raise ValueError(
            f"{path}: tensor data does not match the checksum recorded when it was written "
            "(corrupted file)"
        )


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
    cfg, model = _build(path, ckpt["model_config"])
    _load_state(path, model, ckpt["model_state"])
    return model.eval(), cfg


def _build(path: Path, data: Any) -> tuple[ModelConfig, TrackerNet]:
    """Config and model from a stored model config; any fault names the file."""
    try:
        cfg = model_config_from_dict(data, where=f"{path}: model_config")
        return cfg, build_model(cfg)
    except (TypeError, ValueError, KeyError, RuntimeError) as exc:
        msg = one_line(str(exc))
        raise ValueError(msg if str(path) in msg else f"{path}: model_config: {msg}") from None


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
    # safetensors stores dense, unshared buffers only.
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    meta: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "model_config": model_config_to_dict(cfg),
        "versions": versions(),
        "state_sha256": state_sha256(state),
    }
    if track_config is not None:
        meta["track_config"] = dict(track_config)
    text = json.dumps(meta, indent=2, sort_keys=True)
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
        if side.exists():
            meta = load_json_bounded(side, MAX_SIDECAR_BYTES)
        else:
            with safe_open(str(path), framework="pt") as f:
                text = (f.metadata() or {}).get("tirdtrack", "{}")
            meta = parse_json_text(text, f"{path}: metadata")
    except (SafetensorError, OSError) as exc:
        raise ValueError(f"{path}: cannot read its tirdtrack metadata: {exc}") from None
    found = meta.get("track_config") if isinstance(meta, Mapping) else None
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
        raise ValueError(
            f"{path}: cannot read safetensors (truncated or corrupt?): {one_line(str(exc))}"
        ) from None
    side = path.with_suffix(".json")
    if side.exists():
        meta = load_json_bounded(side, MAX_SIDECAR_BYTES)
        where = str(side)
    elif "tirdtrack" in metadata:
        meta = parse_json_text(metadata["tirdtrack"], f"{path}: metadata")
        where = f"{path}: metadata"
    else:
        raise ValueError(f"{path}: no tirdtrack model config beside it ({side.name}) or inside")
    if not isinstance(meta, Mapping) or not isinstance(meta.get("model_config"), Mapping):
        raise ValueError(f"{where}: lacks 'model_config' (a mapping of the model config)")
    _check_state(path, state, meta.get("state_sha256"))
    cfg, model = _build(path, meta["model_config"])
    _load_state(path, model, state)
    return model.eval(), cfg

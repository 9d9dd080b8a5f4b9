"""Tracker networks: backbones, adaptation layer, transformer, heads, the one ``TrackerNet`` class,
its builder, checkpoints, official STARK import and cross-modal weight transfer.

Public entry points: ``build_model(cfg) -> TrackerNet``,
``save_checkpoint`` / ``load_checkpoint`` / ``read_checkpoint`` / ``export_safetensors`` /
``load_safetensors``, ``load_official_stark(path)``, ``transfer_weights(model, source, ...)``.
"""

from .build import build_model
from .checkpoint import (
    export_safetensors,
    load_checkpoint,
    load_safetensors,
    read_checkpoint,
    save_checkpoint,
)
from .net import TemplateCache, TrackerNet
from .official import load_official_stark, official_stark_config, to_official_state_dict
from .transfer import TransferReport, transfer_weights

__all__ = [
    "TemplateCache",
    "TrackerNet",
    "TransferReport",
    "build_model",
    "export_safetensors",
    "load_checkpoint",
    "load_official_stark",
    "load_safetensors",
    "official_stark_config",
    "read_checkpoint",
    "save_checkpoint",
    "to_official_state_dict",
    "transfer_weights",
]

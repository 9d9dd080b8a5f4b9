"""Tiny variants of every model config (shared by tests/models): each test runs in ~1 s."""

from __future__ import annotations

from pathlib import Path

import torch

from tirdtrack.config.loader import load_config
from tirdtrack.config.model import ModelConfig

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "models"
ALL_CONFIGS = sorted(p.stem for p in CONFIGS.glob("*.yaml"))

#: Shrinks any config while keeping its structure (streams, templates, heads, merge, input layer).
TINY = [
    "model.transformer.d_model=32",
    "model.transformer.nhead=2",
    "model.transformer.dim_feedforward=64",
    "model.head.channels=16",
    "model.template_size=32",
    "model.search_size=64",
]


def tiny_config(name: str, *overrides: str) -> ModelConfig:
    """``configs/models/<name>.yaml`` shrunk by ``TINY`` (ResNets → ResNet-18)."""
    extra = list(TINY)
    full = load_config(CONFIGS / f"{name}.yaml").model
    if full.backbone.name.startswith("resnet"):
        extra.append("model.backbone.name=resnet18")
    return load_config(CONFIGS / f"{name}.yaml", [*extra, *overrides]).model


def inputs(net: torch.nn.Module, size: int, batch: int = 2, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        m: torch.rand(batch, net.in_channels[m], size, size, generator=g) for m in net.modalities
    }

"""AdamW parameter groups for the differential learning rate (paper §IV-E, stark.md §3.1).

Groups: backbone parameters at ``k · base`` and everything else (adapters, projections, modality
embeddings, transformer, heads) at ``base``; each split again into "decay" and "no_decay", since
weight decay on normalisation scales and biases only pulls them towards zero without
regularising anything. ``k = 0`` freezes the backbones outright (rather than keeping a group at
lr 0 that AdamW would still decay). What a stage does not train is frozen first: the score stage
trains only the score head (STARK-ST stage 2); the box stage freezes the score head.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Any

import torch
from torch import nn

__all__ = ["build_optimizer", "check_param_groups", "freeze_for_stage", "param_groups"]

log = logging.getLogger(__name__)

_NORMS = (nn.LayerNorm, nn.GroupNorm, nn.modules.batchnorm._BatchNorm, nn.InstanceNorm2d)


def _matches(name: str, keys: Iterable[str]) -> bool:
    padded = f".{name}."
    return any(f".{k}." in padded or name.startswith(f"{k}.") for k in keys)


def freeze_for_stage(
    model: nn.Module,
    stage: str,
    score_param_keys: Iterable[str],
    backbone_param_keys: Iterable[str],
    backbone_lr_mult: float,
) -> list[str]:
    """Set ``requires_grad = False`` on what this stage does not train; return those names.

    Parameters the model itself built frozen (STARK's conv1/layer1) stay frozen.
    """
    score_keys, bb_keys = tuple(score_param_keys), tuple(backbone_param_keys)
    frozen = []
    for name, p in model.named_parameters():
        is_score = _matches(name, score_keys)
        freeze = (
            (stage == "score" and not is_score)
            or (stage == "box" and is_score)
            or (backbone_lr_mult == 0.0 and _matches(name, bb_keys))
        )
        if freeze and p.requires_grad:
            p.requires_grad_(False)
            frozen.append(name)
    return frozen


def _no_decay_names(model: nn.Module) -> set[str]:
    names = set()
    for mod_name, module in model.named_modules():
        for p_name, _ in module.named_parameters(recurse=False):
            full = f"{mod_name}.{p_name}" if mod_name else p_name
            if isinstance(module, _NORMS) or p_name == "bias" or p_name.endswith("_bias"):
                names.add(full)
    return names


def param_groups(
    model: nn.Module,
    lr: float,
    backbone_lr_mult: float,
    weight_decay: float,
    backbone_param_keys: Iterable[str] = ("backbone",),
) -> list[dict[str, Any]]:
    """AdamW groups of every trainable parameter, each group named (``"backbone"``, …).

    Each group dict has ``name``, ``params``, ``tensor_names``, ``lr``, ``weight_decay`` and
    ``lr_mult`` (its lr over base). Empty groups are omitted.
    """
    bb_keys = tuple(backbone_param_keys)
    no_decay = _no_decay_names(model)
    buckets: dict[str, list[tuple[str, nn.Parameter]]] = {
        "backbone": [],
        "backbone_no_decay": [],
        "rest": [],
        "rest_no_decay": [],
    }
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        part = "backbone" if _matches(name, bb_keys) else "rest"
        buckets[part + ("_no_decay" if name in no_decay else "")].append((name, p))
    groups = []
    for gname, items in buckets.items():
        if not items:
            continue
        mult = backbone_lr_mult if gname.startswith("backbone") else 1.0
        groups.append(
            {
                "name": gname,
                "params": [p for _, p in items],
                "tensor_names": [n for n, _ in items],
                "lr": lr * mult,
                "lr_mult": mult,
                "weight_decay": 0.0 if gname.endswith("no_decay") else weight_decay,
            }
        )
    check_param_groups(model, groups)
    return groups


def check_param_groups(model: nn.Module, groups: list[dict[str, Any]]) -> None:
    """Every trainable parameter in exactly one group, no frozen or foreign one in any.

    Raises:
        ValueError: naming the parameters missing, duplicated or frozen.
    """
    seen: dict[int, str] = {}
    dup = []
    for g in groups:
        for p in g["params"]:
            if id(p) in seen:
                dup.append(f"{seen[id(p)]}/{g['name']}")
            seen[id(p)] = g["name"]
    names = {id(p): n for n, p in model.named_parameters()}
    trainable = {id(p) for p in model.parameters() if p.requires_grad}
    missing = [names[i] for i in trainable - set(seen)]
    extra = [names.get(i, "<not in model>") for i in set(seen) - trainable]
    if dup or missing or extra:
        raise ValueError(
            f"optimiser groups: duplicated {dup[:5]}, missing {missing[:5]}, "
            f"frozen or foreign {extra[:5]}"
        )


def build_optimizer(
    model: nn.Module,
    lr: float,
    backbone_lr_mult: float,
    weight_decay: float,
    betas: tuple[float, float] = (0.9, 0.999),
    backbone_param_keys: Iterable[str] = ("backbone",),
    impl: str = "auto",
) -> torch.optim.AdamW:
    """AdamW over :func:`param_groups`; the group names appear in the lr logs.

    ``impl`` (``train.optimizer_impl``): ``"loop"`` is torch's per-tensor loop (its CPU default),
    ``"foreach"`` the same arithmetic in multi-tensor ops (bit-identical, tests/train/test_speed.py;
    torch's CUDA default), ``"fused"`` one fused kernel (rounds differently); ``"auto"`` =
    ``"foreach"``.
    """
    kinds = {
        "auto": {"foreach": True},
        "loop": {"foreach": False},
        "foreach": {"foreach": True},
        "fused": {"fused": True},
    }
    if impl not in kinds:
        raise ValueError(f"optimiser: unknown implementation {impl!r}; expected {sorted(kinds)}")
    groups = param_groups(model, lr, backbone_lr_mult, weight_decay, backbone_param_keys)
    if not groups:
        raise ValueError("optimiser: the model has no trainable parameters for this stage")
    for g in groups:
        log.info(
            "group %-18s %4d tensors, lr %.3g, wd %.3g",
            g["name"],
            len(g["params"]),
            g["lr"],
            g["weight_decay"],
        )
    return torch.optim.AdamW(groups, lr=lr, betas=betas, weight_decay=weight_decay, **kinds[impl])

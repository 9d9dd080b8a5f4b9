"""Parameter groups and the warm-up + cosine schedule, checked against the formulas."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from tirdtrack.config import load_config
from tirdtrack.models import build_model
from tirdtrack.train import (
    build_optimizer,
    build_scheduler,
    check_param_groups,
    freeze_for_stage,
    lr_factor,
    param_groups,
)


@pytest.fixture(scope="module")
def cfg(tiny):  # type: ignore[no-untyped-def]
    return load_config(CONFIGS / "tird_fast.yaml", list(tiny))


CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "train"


def _names(model: torch.nn.Module) -> dict[int, str]:
    return {id(p): n for n, p in model.named_parameters()}


def test_every_parameter_in_exactly_one_group(cfg) -> None:  # type: ignore[no-untyped-def]
    model = build_model(cfg.model)
    freeze_for_stage(model, "box", ("score_head",), ("backbone",), 0.1)
    groups = param_groups(model, 1e-3, 0.1, 1e-4)
    names = _names(model)
    seen = [names[id(p)] for g in groups for p in g["params"]]
    trainable = [n for n, p in model.named_parameters() if p.requires_grad]
    assert sorted(seen) == sorted(trainable) and len(seen) == len(set(seen))
    by = {g["name"]: g for g in groups}
    assert by["backbone"]["lr"] == pytest.approx(1e-4)
    assert by["rest"]["lr"] == pytest.approx(1e-3)
    assert all(
        ".backbone." in f".{n}"
        for g in groups
        if g["name"].startswith("backbone")
        for n in g["tensor_names"]
    )
    assert not any(
        ".backbone." in n for g in groups if g["name"].startswith("rest") for n in g["tensor_names"]
    )
    # no weight decay on norms and biases; decay on conv/linear weights
    nd = by["rest_no_decay"]["tensor_names"]
    assert by["rest_no_decay"]["weight_decay"] == 0.0 and by["rest"]["weight_decay"] == 1e-4
    norm_types = (torch.nn.LayerNorm, torch.nn.modules.batchnorm._BatchNorm)
    norm_params = {
        f"{mn}.{pn}"
        for mn, m in model.named_modules()
        if isinstance(m, norm_types)
        for pn, _ in m.named_parameters(recurse=False)
    }
    assert any(n.endswith("norm1.weight") for n in nd)
    assert all(n.endswith("bias") or n in norm_params for n in nd)
    decayed = [n for g in groups if g["weight_decay"] > 0 for n in g["tensor_names"]]
    assert not any(n.endswith("bias") or n in norm_params for n in decayed)
    assert any(n.endswith(".bias") for n in by["backbone_no_decay"]["tensor_names"])
    assert not any("score_head" in n for n in seen)  # the box stage freezes the score head
    with pytest.raises(ValueError, match="duplicated"):
        check_param_groups(model, [*groups, groups[0]])


def test_zero_multiplier_freezes_backbone_and_score_stage(cfg) -> None:  # type: ignore[no-untyped-def]
    model = build_model(cfg.model)
    frozen = freeze_for_stage(model, "box", ("score_head",), ("backbone",), 0.0)
    assert any(".backbone." in n for n in frozen)
    groups = param_groups(model, 1e-3, 0.0, 1e-4)
    assert {g["name"] for g in groups} == {"rest", "rest_no_decay"}
    model = build_model(replace(cfg.model, head=replace(cfg.model.head, score_head=True)))
    freeze_for_stage(model, "score", ("score_head",), ("backbone",), 0.1)
    groups = param_groups(model, 1e-3, 0.1, 1e-4)
    names = [n for g in groups for n in g["tensor_names"]]
    assert names and all(n.startswith("score_head.") for n in names)


def test_lr_formula_at_warmup_start_end_and_mid_cosine(cfg) -> None:  # type: ignore[no-untyped-def]
    model = build_model(cfg.model)
    freeze_for_stage(model, "box", ("score_head",), ("backbone",), 0.1)
    base, k = 2e-3, 0.1
    opt = build_optimizer(model, base, k, 1e-4)
    epochs, per_epoch, warm = 10, 4, 2.0
    sched = build_scheduler(opt, epochs, per_epoch, warm, min_lr_ratio=0.0)
    W, T = 8, 40
    lrs = []
    for _ in range(T):
        lrs.append({g["name"]: g["lr"] for g in opt.param_groups})
        opt.step()
        sched.step()

    def expect(it: int) -> float:
        if it < W:
            return (it + 1) / W
        return 0.5 * (1 + math.cos(math.pi * (it - W) / (T - W)))

    for it in (0, W - 1, W, W + (T - W) // 2, T - 1):
        assert lrs[it]["rest"] == pytest.approx(base * expect(it), rel=1e-9)
        assert lrs[it]["backbone"] == pytest.approx(k * base * expect(it), rel=1e-9)
    assert lrs[0]["rest"] == pytest.approx(base / 8)  # warm-up start
    assert lrs[W - 1]["rest"] == pytest.approx(base)  # warm-up end
    assert lrs[W + 16]["rest"] == pytest.approx(base * 0.5)  # mid-cosine (16 of 32)
    assert lr_factor(100, 40, 8, 0.1) == pytest.approx(0.1)

"""The project schema: defaults, validation, and a full resolved-config round trip."""

from __future__ import annotations

from pathlib import Path

import pytest

from tirdtrack.config import (
    ConfigError,
    DatasetSpec,
    ExperimentConfig,
    dump_config,
    load_config,
)


def test_defaults_follow_stark_recipe() -> None:
    cfg = ExperimentConfig()
    assert cfg.data.search_jitter.center == 4.5 and cfg.data.search_jitter.scale == 0.5
    assert cfg.data.template_jitter.center == 0.0 and cfg.data.template_jitter.scale == 0.0
    assert (cfg.train.lr, cfg.train.weight_decay, cfg.train.grad_clip) == (1e-4, 1e-4, 0.1)
    assert (cfg.train.l1_weight, cfg.train.giou_weight) == (5.0, 2.0)
    assert cfg.train.backbone_lr_mult == 0.1 and cfg.train.warmup_epochs == 10.0


def test_resolved_dump_round_trips_with_overrides(tmp_path: Path) -> None:
    top = tmp_path / "e.yaml"
    top.write_text(
        "name: t\nmodel: {modalities: [tir, depth], search_size: 128}\n"
        "data: {train: [{path: d1, weight: 2}, {path: d2}]}\n",
        encoding="utf-8",
    )
    cfg = load_config(top, ["train.lr=2e-4", "model.transformer.enc_layers=2"])
    assert cfg.model.modalities == ("tir", "depth")
    assert cfg.data.train == (DatasetSpec("d1", 2.0), DatasetSpec("d2", 1.0))
    assert cfg.train.lr == 2e-4 and cfg.model.transformer.enc_layers == 2
    dumped = tmp_path / "resolved.yaml"
    dumped.write_text(dump_config(cfg), encoding="utf-8")
    assert load_config(dumped) == cfg


def test_validation_errors_name_the_file(tmp_path: Path) -> None:
    top = tmp_path / "e.yaml"
    top.write_text("train: {warmup_epochs: 20, epochs: 10}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"e\.yaml.*warmup_epochs"):
        load_config(top)
    top.write_text("schema_version: 99\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="schema_version 99"):
        load_config(top)
    top.write_text("trian: {}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="did you mean 'train'"):
        load_config(top)

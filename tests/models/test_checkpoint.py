"""Our checkpoint format: round trips, weights_only loading, atomic writes, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from tirdtrack.config.schema import ExperimentConfig
from tirdtrack.models import (
    build_model,
    export_safetensors,
    load_checkpoint,
    load_safetensors,
    save_checkpoint,
)
from tirdtrack.models.checkpoint import read_checkpoint

from .models_tiny import inputs, tiny_config


def _outputs(net: torch.nn.Module) -> dict[str, torch.Tensor]:
    with torch.no_grad():
        return net.eval()(inputs(net, 32, seed=3), inputs(net, 64, seed=4))


def test_round_trip_weights_only(tmp_path: Path) -> None:
    cfg = tiny_config("tird_fast", "model.head.merge=concat")
    net = build_model(cfg)
    path = save_checkpoint(
        tmp_path / "run" / "ckpt.pth", net, cfg, {"epoch": 7, "loss": [0.5, 0.25]}
    )
    raw = torch.load(path, weights_only=True)
    assert raw["extra"] == {"epoch": 7, "loss": [0.5, 0.25]}
    assert raw["versions"]["torch"] == torch.__version__
    assert raw["model_config"]["modalities"] == ["tir", "depth"]
    assert [p.name for p in path.parent.iterdir()] == ["ckpt.pth"]  # no temporary left behind
    loaded, cfg2 = load_checkpoint(path)
    assert cfg2 == cfg
    a, b = _outputs(net), _outputs(loaded)
    torch.testing.assert_close(b["boxes"], a["boxes"], rtol=0, atol=0)
    torch.testing.assert_close(b["score_logits"], a["score_logits"], rtol=0, atol=0)


def test_experiment_config_is_stored_whole(tmp_path: Path) -> None:
    cfg = tiny_config("stark_t_fast")
    exp = ExperimentConfig(model=cfg)
    path = save_checkpoint(tmp_path / "c.pth", build_model(cfg), exp)
    stored = read_checkpoint(path)["config"]
    assert set(stored) >= {"model", "data", "train", "track"}
    assert stored["model"]["name"] == "stark_t_fast"
    assert load_checkpoint(path)[1] == cfg


def test_corrupt_truncated_and_foreign_files(tmp_path: Path) -> None:
    cfg = tiny_config("stark_t_fast")
    good = save_checkpoint(tmp_path / "good.pth", build_model(cfg), cfg)
    cut = tmp_path / "cut.pth"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ValueError, match=r"cut\.pth"):
        load_checkpoint(cut)
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(ValueError, match=r"junk\.pth"):
        load_checkpoint(junk)
    foreign = tmp_path / "foreign.pth"
    torch.save({"net": {}}, foreign)
    with pytest.raises(ValueError, match="not a tirdtrack-checkpoint"):
        load_checkpoint(foreign)
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "nope.pth")
    raw = torch.load(good, weights_only=True)
    raw["model_config"]["transformer"]["d_model"] = 64
    bad_cfg = tmp_path / "mismatch.pth"
    torch.save(raw, bad_cfg)
    with pytest.raises(ValueError, match="shape"):
        load_checkpoint(bad_cfg)


def test_safetensors_export_and_back(tmp_path: Path) -> None:
    cfg = tiny_config("rgbd_fast")
    net = build_model(cfg)
    path = export_safetensors(tmp_path / "rgbd.safetensors", net, cfg)
    side = json.loads((tmp_path / "rgbd.json").read_text())
    assert side["model_config"]["modalities"] == ["rgb", "depth"]
    loaded, cfg2 = load_safetensors(path)
    assert cfg2 == cfg
    torch.testing.assert_close(_outputs(loaded)["boxes"], _outputs(net)["boxes"], rtol=0, atol=0)
    (tmp_path / "rgbd.json").unlink()  # the file's own metadata is enough
    assert load_safetensors(path)[1] == cfg
    cut = tmp_path / "cut.safetensors"
    cut.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match=r"cut\.safetensors"):
        load_safetensors(cut)

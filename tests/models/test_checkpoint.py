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


def test_missing_keys_nan_weights_and_flipped_bits_are_refused(tmp_path: Path) -> None:
    cfg = tiny_config("tird_fast")
    net = build_model(cfg)
    path = save_checkpoint(tmp_path / "ok.pth", net, cfg)
    raw = torch.load(path, weights_only=True)
    for key in ("model_config", "model_state"):
        broken = {k: v for k, v in raw.items() if k != key}
        torch.save(broken, tmp_path / "no.pth")
        with pytest.raises(ValueError, match=rf"no\.pth: checkpoint lacks '{key}'"):
            load_checkpoint(tmp_path / "no.pth")
    name = next(k for k, v in raw["model_state"].items() if v.is_floating_point())
    nan = dict(raw, model_state=dict(raw["model_state"]))
    nan["model_state"][name] = nan["model_state"][name].clone().fill_(float("nan"))
    torch.save(nan, tmp_path / "nan.pth")
    with pytest.raises(ValueError, match=rf"nan\.pth: tensor '{name}' holds \d+ NaN/inf"):
        load_checkpoint(tmp_path / "nan.pth")
    # a flipped sign (still finite) is caught by the checksum recorded at save
    flip = dict(raw, model_state=dict(raw["model_state"]))
    flip["model_state"][name] = -flip["model_state"][name]
    torch.save(flip, tmp_path / "flip.pth")
    with pytest.raises(ValueError, match=r"flip\.pth: tensor data does not match the checksum"):
        load_checkpoint(tmp_path / "flip.pth")
    bad_cfg = dict(raw, model_config={"modalities": 5})
    torch.save(bad_cfg, tmp_path / "cfg.pth")
    with pytest.raises(ValueError, match=r"cfg\.pth: model_config"):
        load_checkpoint(tmp_path / "cfg.pth")


def test_safetensors_sidecar_faults_name_the_file(tmp_path: Path) -> None:
    cfg = tiny_config("tird_fast")
    path = export_safetensors(tmp_path / "m.safetensors", build_model(cfg), cfg)
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    assert len(meta["state_sha256"]) == 64
    side.write_text("[" * 5000 + "]" * 5000)
    with pytest.raises(ValueError, match=r"m\.json: JSON nested deeper than 32"):
        load_safetensors(path)
    side.write_bytes(b'{"model_config": "\xff"}')
    with pytest.raises(ValueError, match=r"m\.json: file is not UTF-8 text"):
        load_safetensors(path)
    side.write_text(json.dumps({"format": "tirdtrack-checkpoint"}))
    with pytest.raises(ValueError, match=r"m\.json: lacks 'model_config'"):
        load_safetensors(path)
    side.write_text(json.dumps(dict(meta, state_sha256="0" * 64)))
    with pytest.raises(ValueError, match=r"m\.safetensors: tensor data does not match"):
        load_safetensors(path)

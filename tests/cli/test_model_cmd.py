"""``tirdtrack model``: info, official STARK import, safetensors export (through ``main``)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from tirdtrack.cli.main import main
from tirdtrack.models import (
    build_model,
    load_checkpoint,
    load_safetensors,
    official_stark_config,
    save_checkpoint,
    to_official_state_dict,
)

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "models"
TINY = [
    "--set",
    "model.transformer.d_model=32",
    "--set",
    "model.transformer.nhead=2",
    "--set",
    "model.head.channels=16",
]


def test_info_on_a_config(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model", "info", str(CONFIGS / "tird_fast.yaml"), *TINY]) == 0
    out = capsys.readouterr().out
    assert "tird_fast" in out and "['tir', 'depth']" in out
    assert "streams.tir.backbone" in out and "mobilenet_v3_small" in out


@pytest.mark.slow
def test_import_stark_then_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    torch.manual_seed(3)
    cfg = official_stark_config(False)
    net = build_model(cfg).eval()
    official = tmp_path / "STARKS_ep0500.pth.tar"
    torch.save({"net": to_official_state_dict(net), "net_type": "LittleBoy_clean_corner"}, official)
    ours = tmp_path / "stark_s50.pt"
    assert main(["model", "import-stark", str(official), str(ours)]) == 0
    loaded, cfg2 = load_checkpoint(ours)
    assert cfg2 == cfg
    torch.testing.assert_close(
        loaded.state_dict()["query_embed.weight"], net.state_dict()["query_embed.weight"]
    )
    st = tmp_path / "stark_s50.safetensors"
    assert main(["model", "export", str(ours), str(st)]) == 0
    assert (tmp_path / "stark_s50.json").is_file()
    assert load_safetensors(st)[1] == cfg
    capsys.readouterr()


def test_bad_inputs_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"garbage")
    assert main(["model", "info", str(bad)]) == 2
    assert "bad.pt" in capsys.readouterr().err
    assert main(["model", "import-stark", str(tmp_path / "none.pth.tar"), str(bad)]) == 2
    cfg = official_stark_config(False)
    ckpt = save_checkpoint(tmp_path / "c.pt", build_model(cfg), cfg)
    assert main(["model", "info", str(ckpt), "--set", "model.name=x"]) == 2


def test_export_carries_the_runs_track_section_with_val_chosen_overrides(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tirdtrack.config import ExperimentConfig, TrackConfig, load_config
    from tirdtrack.models.checkpoint import safetensors_track_config
    from tirdtrack.track.registry import TrackerSpec, build_tracker

    exp = load_config(CONFIGS / "tird_fast.yaml", TINY[1::2])
    full = ExperimentConfig(model=exp.model, track=TrackConfig(lost_threshold=0.1))
    ckpt = save_checkpoint(tmp_path / "run.pt", build_model(full.model), full)
    st = tmp_path / "m.safetensors"
    args = ["model", "export", str(ckpt), str(st), "--set", "track.depth_window_m=1.0"]
    assert main([*args, "--set", "track.window_influence=0.75"]) == 0
    track = safetensors_track_config(st)
    assert track is not None
    # the run's own setting stays, the overrides are added, the rest are the schema defaults
    assert track["lost_threshold"] == 0.1 and track["depth_window_m"] == 1.0
    assert track["window_influence"] == 0.75 and track["update_interval"] == 200
    tracker = build_tracker(TrackerSpec("net", st))
    assert tracker.depth_window_m == 1.0 and tracker.lost_threshold == 0.1
    capsys.readouterr()
    assert main(["model", "export", str(ckpt), str(st), "--set", "model.name=x"]) == 2
    assert "only track.KEY=VALUE" in capsys.readouterr().err
    assert main(["model", "export", str(ckpt), str(st), "--set", "track.depth_window=1"]) == 2
    assert "depth_window" in capsys.readouterr().err
    assert main(["model", "export", str(ckpt), str(st), "--set", "track.depth_window_m=-1"]) == 2
    assert "depth_window_m" in capsys.readouterr().err

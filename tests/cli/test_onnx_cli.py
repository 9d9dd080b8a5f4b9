"""``tirdtrack model export --format onnx`` (plain, dynamic and static int8), ``track --model
OUT.onnx`` and ``follow`` through ``main``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from tirdtrack.cli.main import EXIT_BAD_INPUT, main
from tirdtrack.io.results import read_results
from tirdtrack.models import build_model, export_safetensors

pytest.importorskip("onnxruntime")


@pytest.fixture
def tiny_safetensors(tmp_path: Path) -> Path:
    from tests.track.blobworld import tiny_config
    from tirdtrack.config.model import BackboneConfig, HeadConfig

    torch.manual_seed(0)
    # the fast family's layout (MobileNetV3 trunk, centre head), shrunk: quick to export
    cfg = tiny_config(
        modalities=("tir",),
        num_templates=1,
        backbone=BackboneConfig("mobilenet_v3_small", ("all",), False),
        head=HeadConfig(type="center", channels=16, score_head=False),
    )
    return export_safetensors(
        tmp_path / "tiny.safetensors", build_model(cfg), cfg, {"lost_threshold": 0.0}
    )


def test_export_onnx_carries_model_and_track_config(tiny_safetensors: Path, tmp_path: Path):
    import onnx

    out = tmp_path / "m.onnx"
    args = ["model", "export", str(tiny_safetensors), str(out), "--set", "track.window=false"]
    assert main(args) == 0
    meta = json.loads((tmp_path / "m.json").read_text())
    assert meta["track_config"]["window"] is False
    assert meta["track_config"]["lost_threshold"] == 0.0
    assert meta["model_config"]["name"] == "tiny_tird"
    props = {p.key: p.value for p in onnx.load(str(out)).metadata_props}
    assert json.loads(props["tirdtrack"]) == meta
    assert (tmp_path / "m.template.onnx").is_file()


def test_int8_exports_run_and_stay_close(tiny_safetensors: Path, tmp_path: Path) -> None:
    from tests.track.blobworld import blob_dataset_folder
    from tirdtrack.io.dataset import open_sequence
    from tirdtrack.track.registry import TrackerSpec, build_tracker
    from tirdtrack.track.runner import track_sequence

    data = blob_dataset_folder(tmp_path / "data", n=4)
    fp32 = tmp_path / "fp32.onnx"
    assert main(["model", "export", str(tiny_safetensors), str(fp32)]) == 0
    dyn, sta = tmp_path / "dyn.onnx", tmp_path / "sta.onnx"
    assert main(["model", "export", str(tiny_safetensors), str(dyn), "--quantize", "dynamic"]) == 0
    args = ["model", "export", str(tiny_safetensors), str(sta), "--quantize", "static"]
    assert main([*args, "--calib", str(data), "--calib-frames", "3"]) == 0
    assert json.loads((tmp_path / "sta.json").read_text())["quantized"] == "static"
    import onnx
    import onnxruntime as ort

    from tirdtrack.track.calibration import record_feeds

    feed = record_feeds(fp32, [open_sequence(data)], max_search=1)["search"][0]
    ref = ort.InferenceSession(str(fp32)).run(None, feed)
    for path, op in ((dyn, "DynamicQuantizeLinear"), (sta, "QuantizeLinear")):
        assert op in {n.op_type for n in onnx.load(str(path)).graph.node}
        got = ort.InferenceSession(str(path)).run(None, feed)
        # size and offset maps are sigmoids in [0, 1]: int8 moves them by a few hundredths
        for a, b in zip(got[1:], ref[1:], strict=True):
            assert np.abs(a - b).max() < 0.1
        assert np.all(np.isfinite(got[0]))
    # the tracker runs an int8 export like any other
    track = track_sequence(build_tracker(TrackerSpec("net", sta)), open_sequence(data))
    assert np.all(np.isfinite(track.boxes_xywh))
    assert main(args) == EXIT_BAD_INPUT  # static without --calib


def test_export_rejects_a_wrong_suffix(tiny_safetensors: Path, tmp_path: Path) -> None:
    bad = ["model", "export", str(tiny_safetensors), str(tmp_path / "m.bin"), "--format", "onnx"]
    assert main(bad) == EXIT_BAD_INPUT


@pytest.mark.slow
def test_track_and_follow_with_the_shipped_model_as_onnx(
    shipped_onnx: Path, sim_crossing: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    res = tmp_path / "res"
    args = ["track", "--model", str(shipped_onnx), "--dataset", str(sim_crossing)]
    assert main([*args, "--out", str(res), "--no-progress"]) == 0
    r = read_results(res, "crossing", 30)
    assert np.all(np.isfinite(r.boxes_xywh)) and np.isfinite(r.range_m[1:]).mean() > 0.8
    capsys.readouterr()
    mcap = tmp_path / "run.mcap"
    args = ["follow", str(sim_crossing), "--model", str(shipped_onnx), "--threads", "1"]
    assert main([*args, "--rate", "0", "--max-frames", "10", "--record", str(mcap)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    summary = json.loads(line)
    assert summary["frames"] == 10 and summary["dropped"] == 0
    assert summary["latency_ms_p50"] > 0 and summary["latency_ms_p99"] >= summary["latency_ms_p50"]
    assert mcap.stat().st_size > 10_000


def test_follow_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["follow", str(tmp_path / "nope.bag"), "--tracker", "identity"]) == EXIT_BAD_INPUT
    assert "not found" in capsys.readouterr().err

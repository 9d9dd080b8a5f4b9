"""``tirdtrack track`` then ``tirdtrack eval`` on a small written dataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.cli.main import EXIT_BAD_INPUT, main
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.io.dataset import write_dataset_list
from tirdtrack.io.results import read_results
from tirdtrack.io.sequence_folder import write_sequence

N, W, H = 15, 64, 48


def _dataset(root: Path) -> Path:
    """Two sequences of a warm 8×16 block walking right over a noisy 8-bit AGC background."""
    yy, xx = np.mgrid[0:H, 0:W]
    for k in range(2):
        rng = np.random.default_rng(k)
        gt = np.array([[10.0 + 2 * i, 16.0 + k, 8.0, 16.0] for i in range(N)])
        tir = []
        for x, y, w, h in gt:
            img = 60 + 5 * rng.standard_normal((H, W))
            img[(xx >= x) & (xx < x + w) & (yy >= y) & (yy < y + h)] += 120
            tir.append(np.clip(img, 0, 255).astype(np.uint8))
        meta = SequenceMeta(f"s{k}", N, W, H, tir=TirEncoding(8, "agc"), tags=("walk",))
        write_sequence(root / f"s{k}", meta, gt, tir)
    write_dataset_list(root, ["s0", "s1"])
    return root


def test_track_then_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _dataset(tmp_path / "data")
    for name in ("hotblob", "identity"):
        out = tmp_path / "res" / name
        args = ["track", "--tracker", name, "--dataset", str(data), "--out", str(out)]
        assert main([*args, "--no-progress"]) == 0
        assert "tracked 2 sequences" in capsys.readouterr().out
        assert read_results(out, "s0", n_frames=N).boxes_xywh.shape == (N, 4)
        # a rerun skips the finished sequences
        assert main([*args, "--no-progress"]) == 0
        assert "tracked 0 sequences" in capsys.readouterr().out
    report = tmp_path / "report"
    code = main(
        [
            "eval",
            str(tmp_path / "res" / "hotblob"),
            f"base={tmp_path / 'res' / 'identity'}",
            "--dataset",
            str(data),
            "--out",
            str(report),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "| hotblob |" in printed and "| base |" in printed
    rows = (report / "table.csv").read_text().splitlines()
    ao = {r.split(",")[0]: float(r.split(",")[1]) for r in rows[1:]}
    assert ao["hotblob"] > 0.7 > ao["base"]
    assert (report / "success_plot.png").is_file() and (report / "table.tex").is_file()


def test_track_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _dataset(tmp_path / "data")
    out = str(tmp_path / "r")
    assert main(["track", "--dataset", str(data), "--out", out]) == EXIT_BAD_INPUT
    assert "give --model CKPT or --tracker" in capsys.readouterr().err
    assert main(["track", "--tracker", "kcf", "--dataset", str(data), "--out", out]) == 2
    assert "unknown tracker 'kcf'" in capsys.readouterr().err
    missing = tmp_path / "none.pt"
    assert main(["track", "--model", str(missing), "--dataset", str(data), "--out", out]) == 2
    assert "none.pt: checkpoint not found" in capsys.readouterr().err
    code = main(
        [
            "track",
            "--tracker",
            "hotblob",
            "--set",
            "track.widen_factor=2",
            "--dataset",
            str(data),
            "--out",
            out,
        ]
    )
    assert code == 2 and "--set needs --config" in capsys.readouterr().err
    code = main(
        [
            "track",
            "--tracker",
            "hotblob",
            "--opt",
            "colour=red",
            "--dataset",
            str(data),
            "--out",
            out,
            "--no-progress",
        ]
    )
    assert code == 2 and "bad options" in capsys.readouterr().err


def test_track_options_are_typed_values() -> None:
    from tirdtrack.cli.main import build_parser

    opts = [
        "update_interval=25",
        "lost_threshold=1e-3",
        "widen_factor=1.25",
        "threshold=otsu",
        "window=false",
    ]
    argv = ["track", "--tracker", "hotblob", "--dataset", "d", "--out", "o"]
    args = build_parser().parse_args([*argv, *[a for kv in opts for a in ("--opt", kv)]])
    got = dict(args.opt)
    assert got == {
        "update_interval": 25,
        "lost_threshold": 0.001,
        "widen_factor": 1.25,
        "threshold": "otsu",
        "window": False,
    }
    # exact types: 25.0 == 25 and 1 == True, so equality alone cannot tell them apart
    assert {k: type(v) for k, v in got.items()} == {
        "update_interval": int,
        "lost_threshold": float,
        "widen_factor": float,
        "threshold": str,
        "window": bool,
    }
    with pytest.raises(SystemExit):
        build_parser().parse_args([*argv, "--opt", "no_value"])


def _tiny_checkpoint(path: Path, tir_mode: str) -> Path:
    import torch

    from tirdtrack.config.model import (
        BackboneConfig,
        HeadConfig,
        InputEncoding,
        ModelConfig,
        TransformerConfig,
    )
    from tirdtrack.models import build_model, save_checkpoint

    torch.manual_seed(0)
    cfg = ModelConfig(
        name="tiny_t",
        modalities=("tir",),
        template_size=32,
        search_size=64,
        backbone=BackboneConfig("resnet18", ("all",), True),
        transformer=TransformerConfig(32, 2, 1, 1, 64, 0.0),
        head=HeadConfig(channels=16, score_head=True),
        encoding=InputEncoding(tir_mode=tir_mode),
    )
    return save_checkpoint(path, build_model(cfg), cfg, {})


@pytest.mark.slow
def test_track_with_a_checkpoint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import torch

    torch.set_num_threads(1)  # the test machine is shared; one thread is faster there
    data = _dataset(tmp_path / "data")
    ckpt = _tiny_checkpoint(tmp_path / "agc.pt", "agc")
    out = tmp_path / "net"
    args = ["track", "--model", str(ckpt), "--dataset", str(data), "--out", str(out)]
    assert main([*args, "--no-progress", "--opt", "lost_threshold=0"]) == 0
    boxes = read_results(out, "s1", n_frames=N).boxes_xywh
    assert np.all(np.isfinite(boxes)) and np.all(boxes[:, 0] + boxes[:, 2] <= W)
    # a model that expects raw counts refuses 8-bit AGC frames with a clear message
    raw = _tiny_checkpoint(tmp_path / "raw.pt", "range")
    args = ["track", "--model", str(raw), "--dataset", str(data), "--out", str(tmp_path / "x")]
    assert main([*args, "--no-progress"]) == EXIT_BAD_INPUT
    assert "needs raw counts but the frames are 8-bit AGC" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["../../x", "sub/dir", "x" * 300])
def test_sequence_name_from_meta_cannot_escape_out(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    data = _dataset(tmp_path / "deep" / "data")
    meta = data / "s0" / "meta.json"
    d = json.loads(meta.read_text())
    d["name"] = name
    meta.write_text(json.dumps(d))
    out = tmp_path / "deep" / "data" / "res"
    args = ["track", "--tracker", "identity", "--dataset", str(data / "s0"), "--out", str(out)]
    assert main([*args, "--no-progress"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{meta}: meta: sequence name" in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.rglob("x*.txt")) and not out.exists()


def test_directory_as_groundtruth_is_a_clean_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _dataset(tmp_path / "data")
    gt = data / "s0" / "groundtruth.txt"
    gt.unlink()
    gt.mkdir()
    args = ["track", "--tracker", "identity", "--dataset", str(data), "--out", str(tmp_path / "r")]
    assert main([*args, "--no-progress"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert str(gt) in err and "Traceback" not in err

"""``tirdtrack train``: a tiny run end to end, resume, and exit code 2 on bad input."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from tirdtrack.cli.main import main
from tirdtrack.data import synthetic_dataset
from tirdtrack.io import write_dataset_list, write_sequence

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "train"
TINY = [
    "model.template_size=32",
    "model.search_size=64",
    "model.transformer.d_model=32",
    "model.transformer.nhead=2",
    "model.transformer.enc_layers=1",
    "model.transformer.dec_layers=1",
    "model.transformer.dim_feedforward=64",
    "model.head.channels=16",
    "train.batch_size=2",
    "train.samples_per_epoch=2",
    "train.epochs=2",
    "train.warmup_epochs=0",
    "train.progress=false",
    "train.tensorboard=false",
    "train.checkpoint_every=1",
    "data.val=[]",
    "data.max_gap=5",
]


@pytest.fixture()
def dataset(tmp_path: Path) -> Path:
    root = tmp_path / "data"
    seqs = synthetic_dataset(2, n_frames=8, width=64, height=48)
    for s in seqs:
        write_sequence(
            root / s.name,
            s.meta,
            s.gt_xywh,
            tir=(s.load("tir", i) for i in range(len(s))),
            depth_m=(s.load("depth", i) for i in range(len(s))),
        )
    write_dataset_list(root, [s.name for s in seqs])
    return root


def test_train_then_resume(tmp_path: Path, dataset: Path, capsys: pytest.CaptureFixture) -> None:
    torch.set_num_threads(1)  # 2 shared cores: more threads only contend
    sets = [a for kv in [*TINY, f"data.train=[{{path: {dataset}}}]"] for a in ("--set", kv)]
    out = tmp_path / "runs"
    rc = main(
        ["train", str(CONFIGS / "tird_fast.yaml"), *sets, "--out", str(out), "--until-epoch", "1"]
    )
    assert rc == 0
    run = out / "tird_fast-001"
    assert (run / "config.yaml").is_file() and (run / "checkpoints" / "epoch_0001.pt").is_file()
    assert not (run / "final.pt").exists()
    assert main(["train", "--resume", str(run)]) == 0
    assert (run / "final.pt").is_file()
    assert "2 epochs" in capsys.readouterr().out


def test_bad_input_exit_code(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # nothing may be written, but never into the checkout
    assert main(["train", str(CONFIGS / "tird_fast.yaml"), "--set", "train.lrr=1"]) == 2
    assert "did you mean 'lr'" in capsys.readouterr().err
    assert main(["train", str(tmp_path / "missing.yaml")]) == 2
    assert main(["train"]) == 2
    assert main(["train", str(CONFIGS / "tird_fast.yaml"), "--init", "nonsense"]) == 2

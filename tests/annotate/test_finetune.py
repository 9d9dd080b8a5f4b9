"""``run_finetune``: the split, the before/after scores, resume, refusals (tiny, CPU)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.annotate.finetune import FinetuneConfig, run_finetune, split_frames
from tirdtrack.config import resolve_track_config
from tirdtrack.demo import shipped_model
from tirdtrack.io import open_sequence, read_dataset
from tirdtrack.models.checkpoint import load_safetensors, safetensors_track_config


def test_split_frames_holds_out_the_end_and_leaves_the_gap() -> None:
    assert split_frames(10, 0.3, 0) == (range(0, 7), range(7, 10))
    assert split_frames(10, 0.3, 2) == (range(0, 5), range(7, 10))
    assert split_frames(11, 0.3, 0) == (range(0, 7), range(7, 11))  # ceil(3.3) = 4 held out


def test_config_refuses_nonsense() -> None:
    with pytest.raises(ValueError, match="holdout fraction"):
        FinetuneConfig(holdout_frac=1.0)
    with pytest.raises(ValueError, match="split must be"):
        FinetuneConfig(split="random")  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def sim_seq(tmp_path_factory) -> Path:
    from tirdtrack.sim.writer import simulate_sequence

    return simulate_sequence(tmp_path_factory.mktemp("ft") / "walk", "walk", 2, 30)


@pytest.mark.slow
def test_finetune_scores_before_and_after_and_resumes(sim_seq: Path, tmp_path: Path) -> None:
    model = shipped_model("stark_t_fast")
    assert model is not None
    out = tmp_path / "ft"
    cfg = FinetuneConfig(epochs=1, samples_per_epoch=8, batch_size=4, num_threads=1)
    res = run_finetune(sim_seq, model, out, cfg, progress=False)
    src = open_sequence(sim_seq)
    (train,) = read_dataset(out / "data" / "train")
    (held,) = read_dataset(out / "data" / "holdout")
    # the last ceil(30 * 0.3) = 9 frames are held out, the first 21 train
    assert (len(train), len(held)) == (21, 9)
    np.testing.assert_array_equal(held.gt_xywh, src.gt_xywh[21:])
    np.testing.assert_array_equal(held.load("tir", 0), src.load("tir", 21))
    assert held.meta.provenance["finetune"]["frames"] == [21, 30]
    assert held.modalities == ("tir", "depth")  # depth travels for the tracker's depth window
    # scored on the held-out frames only: 9 visible, the first one is the init frame
    assert res.before.frames == int(np.isfinite(src.gt_xywh[21:, 0]).sum())
    assert 0.0 <= res.before.ao <= 1.0 and 0.0 <= res.after.ao <= 1.0
    report = json.loads((out / "finetune.json").read_text())
    assert report["before"]["ao"] == res.before.ao and report["after"]["ao"] == res.after.ao
    assert "AO" in res.report.read_text()
    net, mcfg = load_safetensors(res.model)
    shipped, shipped_cfg = load_safetensors(model)
    assert mcfg == shipped_cfg
    # two optimiser steps moved the weights (the export is not the starting model)
    theirs = shipped.state_dict()
    assert any(not (v == theirs[k]).all() for k, v in net.state_dict().items())
    # the tracker settings travel: the same resolved TrackConfig (the export writes every field)
    resolved = resolve_track_config(None, safetensors_track_config(res.model), where="finetuned")
    shipped_track = resolve_track_config(None, safetensors_track_config(model), where="shipped")
    assert resolved == shipped_track
    # a rerun reuses everything: same scores, no second training run
    again = run_finetune(sim_seq, model, out, cfg, progress=False)
    assert (again.before, again.after) == (res.before, res.after)
    assert len(list((out / "runs").iterdir())) == 1
    with pytest.raises(ValueError, match="holds another split"):
        run_finetune(sim_seq, model, out, FinetuneConfig(holdout_frac=0.5), progress=False)


def test_unannotated_or_wrong_modality_data_is_refused(tmp_path: Path) -> None:
    from .conftest import write_tiny

    seq = write_tiny(tmp_path / "s", n=6, depth=False)
    (seq / "groundtruth.txt").write_text("nan,nan,nan,nan\n" * 6)
    with pytest.raises(ValueError, match="no sequence has at least 2 annotated frames"):
        run_finetune(seq, shipped_model("stark_t_fast"), tmp_path / "o", progress=False)
    write_tiny(tmp_path / "t", n=6, depth=False)
    with pytest.raises(ValueError, match=r"the model's modalities \['tir', 'depth'\]"):
        run_finetune(tmp_path / "t", shipped_model("tird_fast"), tmp_path / "o2", progress=False)

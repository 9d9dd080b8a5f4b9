"""Dataset sources: opening configured folders, the simulator cache, modality filtering."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tirdtrack.config.schema import DatasetSpec
from tirdtrack.data import load_datasets, open_dataset, synthetic_dataset
from tirdtrack.data.sources import simulate_cache
from tirdtrack.io import write_dataset_list, write_sequence


def _write(root: Path, with_depth: bool) -> None:
    seqs = synthetic_dataset(2, n_frames=4, width=32, height=24)
    for s in seqs:
        depth = (s.load("depth", i) for i in range(len(s))) if with_depth else None
        write_sequence(
            root / s.name,
            s.meta,
            s.gt_xywh,
            tir=(s.load("tir", i) for i in range(len(s))),
            depth_m=depth,
        )
    write_dataset_list(root, [s.name for s in seqs])


def test_relative_paths_and_modality_filter(tmp_path: Path) -> None:
    _write(tmp_path / "a", with_depth=True)
    _write(tmp_path / "b", with_depth=False)
    specs = [DatasetSpec("a", 2.0), DatasetSpec("b", 1.0)]
    datasets, weights = load_datasets(specs[:1], ("tir", "depth"), base_dir=tmp_path)
    assert [len(d) for d in datasets] == [2] and weights == [2.0]
    with pytest.raises(ValueError, match=r"dataset b: no sequence has all of \['tir', 'depth'\]"):
        load_datasets(specs, ("tir", "depth"), base_dir=tmp_path)
    with pytest.raises(FileNotFoundError, match="folder not found"):
        open_dataset(DatasetSpec("nothere"), base_dir=tmp_path)


def test_simulator_cache_is_generated_once(tmp_path: Path) -> None:
    spec = DatasetSpec("cache/val", sim_suite="val", sim_sequences=1, sim_frames=2, sim_seed=3)
    seqs = open_dataset(spec, base_dir=tmp_path)
    root = tmp_path / "cache" / "val"
    assert len(seqs) == 1 and len(seqs[0]) == 2 and (root / "list.txt").is_file()
    assert set(seqs[0].modalities) >= {"tir", "depth"}
    assert not (tmp_path / "cache" / "val.partial").exists()
    mtime = (root / "list.txt").stat().st_mtime_ns
    open_dataset(spec, base_dir=tmp_path)  # cached: not simulated again
    assert (root / "list.txt").stat().st_mtime_ns == mtime
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x.txt").write_text("x")
    with pytest.raises(FileNotFoundError, match=r"not empty but has no list\.txt"):
        open_dataset(DatasetSpec("junk", sim_suite="val"), base_dir=tmp_path)
    with pytest.raises(ValueError, match="no sim_suite"):
        simulate_cache(DatasetSpec("x"), tmp_path / "x")


def test_stale_simulator_cache_is_never_mixed_with_a_new_one(tmp_path: Path) -> None:
    from tirdtrack.sim import SIM_VERSION

    spec = DatasetSpec("cache/val", sim_suite="val", sim_sequences=1, sim_frames=2, sim_seed=3)
    old = tmp_path / "cache" / "val"
    old.mkdir(parents=True)
    (old / "list.txt").write_text("old_sequence\n")  # a cache from before versioning (= 1)
    seqs = open_dataset(spec, base_dir=tmp_path)
    new = tmp_path / "cache" / f"val-sim{SIM_VERSION}"
    assert (new / "sim_version.txt").read_text().strip() == str(SIM_VERSION)
    assert len(seqs) == 1 and seqs[0].name != "old_sequence"
    assert (old / "list.txt").read_text() == "old_sequence\n"  # left alone
    assert (
        json.loads((new / seqs[0].name / "meta.json").read_text())["provenance"]["sim_version"]
        == SIM_VERSION
    )
    (old / "sim_version.txt").write_text("x\n")
    with pytest.raises(ValueError, match=r"sim_version\.txt: not a simulator version number"):
        open_dataset(spec, base_dir=tmp_path)


def test_real_rgbt234_sequence_feeds_the_pair_pipeline(shared_data: Path) -> None:
    # a real thermal sequence in a foreign layout (8-bit AGC frames): the phase-1 data path
    from tirdtrack.config.schema import DataConfig
    from tirdtrack.core.modality import InputEncoding
    from tirdtrack.data import CropGeometry, build_pair_dataset

    spec = DatasetSpec(str(shared_data / "rgbt234_diamond"))
    datasets, weights = load_datasets([spec], ("tir",))
    seq = datasets[0][0]
    assert len(seq) == 454 and seq.has("tir")
    ds = build_pair_dataset(
        DataConfig(),
        datasets,
        weights,
        CropGeometry(64, 128, 2.0, 4.0),
        ("tir",),
        InputEncoding(tir_mode="agc"),
        samples=3,
        seed=0,
    )
    for i in range(3):
        item = ds[i]
        assert item["search"]["tir"].shape == (1, 128, 128)
        x, y, w, h = item["search_box"].tolist()
        # the ~14x32 px pedestrian, cropped at factor 4 around a jittered box
        assert 0.05 < w < 0.6 and 0.1 < h < 1.2 and -0.5 < x < 1.0 and -0.5 < y < 1.0

"""Dataset sources: opening configured folders, the simulator cache, modality filtering."""

from __future__ import annotations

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

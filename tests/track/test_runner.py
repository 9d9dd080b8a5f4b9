"""The dataset runner: result files, skipping finished sequences, parallel workers, and the
baselines scored end to end (track → eval)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.eval.report import evaluate_results
from tirdtrack.io.dataset import read_dataset
from tirdtrack.io.results import read_results, result_paths
from tirdtrack.track.registry import TrackerSpec
from tirdtrack.track.runner import run_dataset


def test_run_writes_results_and_skips_finished(
    blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    seqs = read_dataset(blob_dataset())
    out = tmp_path / "hotblob"
    first = run_dataset(TrackerSpec("hotblob"), seqs, out, progress=False)
    assert sorted(first.tracked) == ["walk0", "walk1"] and first.frames == 40
    res = read_results(out, "walk1", n_frames=20)
    np.testing.assert_array_equal(res.boxes_xywh[0], seqs[1].gt_xywh[0])  # line 1 = init box
    assert res.confidence is not None and res.confidence[0] == 1.0
    assert res.time_s is not None and np.all(res.time_s > 0)
    assert res.range_m is not None and np.nanmedian(res.range_m) == pytest.approx(3.0, rel=0.1)
    stamp = result_paths(out, "walk0")["boxes"].stat().st_mtime_ns
    again = run_dataset(TrackerSpec("hotblob"), seqs, out, progress=False)
    assert again.tracked == [] and sorted(again.skipped) == ["walk0", "walk1"]
    assert result_paths(out, "walk0")["boxes"].stat().st_mtime_ns == stamp
    # a truncated box file counts as unfinished and is redone
    p = result_paths(out, "walk0")["boxes"]
    p.write_text("".join(p.read_text().splitlines(keepends=True)[:5]))
    assert run_dataset(TrackerSpec("hotblob"), seqs, out, progress=False).tracked == ["walk0"]


def test_hotblob_beats_identity_end_to_end(
    blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    seqs = read_dataset(blob_dataset())
    for name in ("identity", "hotblob"):
        run_dataset(TrackerSpec(name), seqs, tmp_path / name, progress=False)
    rep = evaluate_results({n: tmp_path / n for n in ("identity", "hotblob")}, seqs)
    hb, ident = rep.trackers["hotblob"], rep.trackers["identity"]
    assert hb.ao > 0.7 and hb.ao > ident.ao + 0.3
    assert hb.lt_f > ident.lt_f
    assert set(rep.by_tag) == {"clear", "occlusion"}


@pytest.mark.slow
def test_parallel_workers_give_the_same_boxes(
    blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    seqs = read_dataset(blob_dataset())
    run_dataset(TrackerSpec("hotblob"), seqs, tmp_path / "one", workers=1, progress=False)
    summary = run_dataset(TrackerSpec("hotblob"), seqs, tmp_path / "two", workers=2, progress=False)
    assert sorted(summary.tracked) == ["walk0", "walk1"]
    for s in seqs:
        a = read_results(tmp_path / "one", s.name).boxes_xywh
        b = read_results(tmp_path / "two", s.name).boxes_xywh
        np.testing.assert_array_equal(a, b)


def test_sequence_opening_with_target_hidden_starts_at_first_box(tmp_path: Path) -> None:
    from blobworld import blob_sequence

    seq = blob_sequence(6)
    seq.gt_xywh[:2] = np.nan
    run_dataset(TrackerSpec("identity"), [seq], tmp_path / "r", progress=False)
    res = read_results(tmp_path / "r", "blob", n_frames=6)
    np.testing.assert_array_equal(res.boxes_xywh, np.tile(seq.gt_xywh[2], (6, 1)))
    np.testing.assert_array_equal(res.confidence, [0, 0, 1, 1, 1, 1])
    assert res.time_s[0] == 0.0 and res.time_s[2] > 0
    seq.gt_xywh[:] = np.nan
    with pytest.raises(ValueError, match="no frame has a ground-truth box"):
        run_dataset(TrackerSpec("identity"), [seq], tmp_path / "r2", progress=False)

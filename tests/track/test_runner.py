"""The dataset runner: result files, skipping finished sequences, parallel workers, and the
baselines scored end to end (track → eval)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.core.boxes import box_iou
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
    from tests.track.blobworld import blob_sequence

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


@pytest.fixture(scope="module")
def sim_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two short sequences from the project's simulator (engineer "sim")."""
    from tirdtrack.sim.writer import simulate_suite

    root = tmp_path_factory.mktemp("sim") / "test"
    simulate_suite(root, "test", 1, 2, 12)
    return root


@pytest.mark.slow
def test_baselines_on_simulated_dataset_through_track_and_eval(
    sim_dataset: Path, tmp_path: Path
) -> None:
    from tirdtrack.cli.main import main

    for name in ("identity", "hotblob"):
        args = ["track", "--tracker", name, "--dataset", str(sim_dataset)]
        assert main([*args, "--out", str(tmp_path / name), "--no-progress"]) == 0
    report = tmp_path / "report"
    args = ["eval", str(tmp_path / "identity"), str(tmp_path / "hotblob")]
    assert main([*args, "--dataset", str(sim_dataset), "--out", str(report)]) == 0
    rows = {r.split(",")[0]: r.split(",") for r in (report / "table.csv").read_text().splitlines()}
    assert 0.0 <= float(rows["hotblob"][1]) <= 1.0 and 0.0 <= float(rows["identity"][1]) <= 1.0
    seqs = read_dataset(sim_dataset)
    ranged, on_person = 0, 0
    for s in seqs:
        res = read_results(tmp_path / "hotblob", s.name, n_frames=len(s))
        # where HotBlob's box is on the person, the LiDAR depth gives a range in most frames
        # (outdoor scenes have sky without returns, so frames off the person may have none)
        on = box_iou(res.boxes_xywh, s.gt_xywh) > 0.5
        on_person += int(on.sum())
        ranged += int(np.isfinite(res.range_m[on]).sum())
    assert on_person >= 10 and ranged > 0.8 * on_person


@pytest.mark.slow
def test_untrained_tiny_model_on_simulated_sequence(sim_dataset: Path) -> None:
    import torch

    from tests.track.blobworld import tiny_config
    from tirdtrack.models import build_model
    from tirdtrack.track.net_tracker import NetTracker
    from tirdtrack.track.runner import track_sequence

    torch.manual_seed(0)
    cfg = tiny_config()
    seq = read_dataset(sim_dataset)[0]
    tracker = NetTracker(build_model(cfg), cfg.encoding, "cpu", lost_threshold=0.0)
    res = track_sequence(tracker, seq)
    b = res.boxes_xywh
    W, H = seq.meta.width, seq.meta.height
    assert np.all(np.isfinite(b)) and np.all(b[:, 2:] > 0)
    assert (
        np.all(b[:, :2] >= 0) and np.all(b[:, 0] + b[:, 2] <= W) and np.all(b[:, 1] + b[:, 3] <= H)
    )
    assert np.all(np.isfinite(res.confidence))


@pytest.mark.parametrize("name", ["../../x", "sub/dir", "x" * 300, ".."])
def test_result_files_never_land_outside_out(
    name: str, blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    from dataclasses import replace

    from tirdtrack.core.sequence import Sequence
    from tirdtrack.io import DatasetError

    seq = read_dataset(blob_dataset(n_seq=1))[0]
    # Sequence bypasses SequenceMeta's own check only through object.__setattr__: what a
    # foreign reader with a bug could hand over.
    meta = replace(seq.meta, name="ok")
    object.__setattr__(meta, "name", name)
    evil = Sequence(meta, seq.gt_xywh, {"tir": seq._loaders["tir"]})
    out = tmp_path / "a" / "b" / "out"
    before = sorted(p for p in tmp_path.rglob("*") if "dataset" not in p.parts)
    with pytest.raises(DatasetError, match="cannot hold results"):
        run_dataset(TrackerSpec("identity"), [evil], out, progress=False)
    after = sorted(p for p in tmp_path.rglob("*") if "dataset" not in p.parts and p != out)
    assert [p for p in after if p not in before and not p.is_dir()] == []


def test_result_symlink_out_of_the_folder_is_not_followed(
    blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    from tirdtrack.io import DatasetError

    seqs = read_dataset(blob_dataset(n_seq=1))
    out = tmp_path / "out"
    out.mkdir()
    target = tmp_path / "elsewhere.txt"
    (out / "walk0.txt").symlink_to(target)
    with pytest.raises(DatasetError, match="would be written outside"):
        run_dataset(TrackerSpec("identity"), seqs, out, progress=False)
    assert not target.exists()


def test_resume_checks_what_it_skips(
    blob_dataset: Callable[..., Path], tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    import json

    from tirdtrack.track.runner import MANIFEST_FILE

    seqs = read_dataset(blob_dataset())
    out = tmp_path / "res"
    run_dataset(TrackerSpec("identity"), seqs, out, progress=False)
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    assert manifest["run"]["tracker"] == "identity" and manifest["run"]["model_sha256"] is None
    assert manifest["sequences"]["walk0"]["n_frames"] == 20
    # another tracker in the same folder: nothing is reused, and the log says why
    with caplog.at_level("WARNING"):
        s = run_dataset(TrackerSpec("hotblob"), seqs, out, progress=False)
    assert sorted(s.tracked) == ["walk0", "walk1"] and s.skipped == []
    assert "written by another run (differs in tracker)" in s.redone["walk0"]
    assert "tracking again" in caplog.text
    # other options of the same tracker: also another run
    s = run_dataset(
        TrackerSpec("hotblob", options={"threshold": "otsu"}), seqs, out, progress=False
    )
    assert "differs in options" in s.redone["walk1"]
    # 20 lines of garbage are not "finished"
    spec = TrackerSpec("hotblob", options={"threshold": "otsu"})
    result_paths(out, "walk1")["boxes"].write_text("garbage\n" * 20)
    s = run_dataset(spec, seqs, out, progress=False)
    assert s.tracked == ["walk1"] and "do not parse" in s.redone["walk1"]
    # a folder without a manifest (an older tirdtrack, or copied files) is not trusted
    (out / MANIFEST_FILE).unlink()
    s = run_dataset(spec, seqs, out, progress=False)
    assert sorted(s.tracked) == ["walk0", "walk1"] and "no manifest.json" in s.redone["walk0"]
    assert run_dataset(spec, seqs, out, progress=False).skipped == ["walk0", "walk1"]


def test_interrupted_run_resumes_to_the_same_boxes(
    blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    import json

    from tirdtrack.track.runner import MANIFEST_FILE

    seqs = read_dataset(blob_dataset())
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    run_dataset(TrackerSpec("hotblob"), seqs, whole, progress=False)
    run_dataset(TrackerSpec("hotblob"), seqs, cut, progress=False)
    # interrupted after walk0: walk1's files half-written, its manifest entry not yet added
    m = json.loads((cut / MANIFEST_FILE).read_text())
    del m["sequences"]["walk1"]
    (cut / MANIFEST_FILE).write_text(json.dumps(m))
    p = result_paths(cut, "walk1")["boxes"]
    p.write_text(p.read_text()[:40])
    s = run_dataset(TrackerSpec("hotblob"), seqs, cut, progress=False)
    assert s.skipped == ["walk0"] and s.tracked == ["walk1"]
    for name in ("walk0", "walk1"):
        for key in ("boxes", "confidence", "range"):
            a, b = result_paths(whole, name)[key], result_paths(cut, name)[key]
            assert a.read_bytes() == b.read_bytes(), (name, key)


def test_model_checksum_covers_the_file_and_its_sidecar(tmp_path: Path) -> None:
    from tirdtrack.track.runner import model_sha256

    (tmp_path / "m.safetensors").write_bytes(b"weights")
    a = model_sha256(tmp_path / "m.safetensors")
    (tmp_path / "m.json").write_text("{}")
    b = model_sha256(tmp_path / "m.safetensors")
    (tmp_path / "m.safetensors").write_bytes(b"weightz")
    c = model_sha256(tmp_path / "m.safetensors")
    assert len({a, b, c}) == 3 and model_sha256(None) is None


def test_a_run_on_part_of_the_dataset_keeps_the_other_entries(
    blob_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    seqs = read_dataset(blob_dataset())
    out = tmp_path / "res"
    run_dataset(TrackerSpec("identity"), seqs, out, progress=False)
    again = run_dataset(TrackerSpec("identity"), seqs[:1], out, progress=False, overwrite=True)
    assert again.tracked == ["walk0"] and again.redone == {"walk0": "--overwrite"}
    assert run_dataset(TrackerSpec("identity"), seqs, out, progress=False).skipped == [
        "walk0",
        "walk1",
    ]

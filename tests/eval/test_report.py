"""Reports from result folders: values, per-tag breakdown, every artefact written."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.eval.report import evaluate_results, render_latex, tracker_name, write_report
from tirdtrack.io import DatasetError
from tirdtrack.io.dataset import read_dataset, write_dataset_list
from tirdtrack.io.results import SequenceResult, write_results
from tirdtrack.io.sequence_folder import write_sequence

N, W, H = 6, 32, 24


def _dataset(root: Path) -> list:
    tags = {"a": ("dark", "occlusion"), "b": ("dark",)}
    for k, (name, tg) in enumerate(tags.items()):
        gt = np.tile([4.0 + k, 5.0, 8.0, 10.0], (N, 1))
        gt[:, 0] += np.arange(N)
        if name == "a":
            gt[3] = np.nan
        meta = SequenceMeta(name, N, W, H, tir=TirEncoding(8, "agc"), tags=tg)
        tir = [np.full((H, W), 20 * i, np.uint8) for i in range(N)]
        write_sequence(root / name, meta, gt, tir)
    write_dataset_list(root, list(tags))
    return read_dataset(root)


def _write_tracker(root: Path, seqs: list, shift: float) -> Path:
    for s in seqs:
        boxes = s.gt_xywh.copy()
        boxes[np.isnan(boxes).any(axis=1)] = [0, 0, 8, 10]
        boxes[1:, 0] += shift
        conf = np.where(np.isnan(s.gt_xywh).any(axis=1), 0.05, 0.9)
        write_results(root, s.name, SequenceResult(boxes, conf, np.full(N, 0.02)))
    return root


def test_report_values_and_files(tmp_path: Path) -> None:
    seqs = _dataset(tmp_path / "data")
    perfect = _write_tracker(tmp_path / "perfect", seqs, 0.0)
    shifted = _write_tracker(tmp_path / "shifted", seqs, 4.0)
    rep = evaluate_results({"perfect": perfect, "shifted": shifted}, seqs, dataset="data")
    p, s = rep.trackers["perfect"], rep.trackers["shifted"]
    assert p.ao == pytest.approx(1.0) and p.sr[0.85] == 1.0
    # a 4 px shift of an 8×10 box: IoU = 40 / 120 = 1/3
    assert s.ao == pytest.approx(1 / 3) and s.sr[0.5] == 0.0
    assert p.fps == pytest.approx(50.0)
    assert rep.tag_counts == {"dark": 2, "occlusion": 1}
    assert rep.by_tag["occlusion"]["perfect"].n_sequences == 1

    paths = write_report(rep, tmp_path / "report")
    for key in (
        "markdown",
        "csv",
        "latex",
        "json",
        "scenarios",
        "success_plot",
        "precision_plot",
        "prre_plot",
    ):
        assert paths[key].is_file() and paths[key].stat().st_size > 0, key
    md = paths["markdown"].read_text()
    assert "| perfect | 1.000 | 1.000 | 1.000 |" in md
    assert "frame 0 dropped" in md  # conventions stated
    rows = list(csv.DictReader(paths["csv"].open()))
    assert [r["Tracker"] for r in rows] == ["perfect", "shifted"]
    assert float(rows[1]["AO"]) == pytest.approx(0.333, abs=1e-3)
    scen = list(csv.DictReader(paths["scenarios"].open()))
    assert {r["Scenario"] for r in scen} == {"dark", "occlusion"}
    data = json.loads(paths["json"].read_text())
    assert data["trackers"]["shifted"]["sequences"]["a"]["n_visible"] == N - 1
    assert r"\textbf{1.000}" in render_latex(rep)
    assert paths["success_plot"].read_bytes()[:4] == b"\x89PNG"


def test_missing_results_name_the_file(tmp_path: Path) -> None:
    seqs = _dataset(tmp_path / "data")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match=r"empty/a\.txt: no results for sequence 'a'"):
        evaluate_results({"x": tmp_path / "empty"}, seqs)


def test_tracker_name_spec(tmp_path: Path) -> None:
    assert tracker_name("mine=/some/where")[0] == "mine"
    assert tracker_name(tmp_path)[0] == tmp_path.name

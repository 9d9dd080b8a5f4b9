"""Datasets (list.txt), layout detection, open_sequence dispatch and sequence summaries."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io import DatasetError
from tirdtrack.io.dataset import (
    detect_layout,
    format_summary,
    open_path,
    open_sequence,
    read_dataset,
    read_dataset_list,
    sample_indices,
    summarize_sequence,
    write_dataset_list,
)
from tirdtrack.io.sequence_folder import write_sequence

from .tinyseq import H, N, W, tiny_data, tiny_meta

Make = Callable[..., Path]


def test_dataset_round_trip_keeps_order(tiny_sequence: Make, tmp_path: Path) -> None:
    tiny_sequence("b", seed=1)
    tiny_sequence("a", seed=2)
    write_dataset_list(tmp_path, ["b", "a"])
    assert (tmp_path / "list.txt").read_text() == "b\na\n"
    seqs = read_dataset(tmp_path)
    assert [s.name for s in seqs] == ["b", "a"]
    np.testing.assert_array_equal(seqs[1].load("tir", 0), tiny_data(2)["tir"][0])
    assert [s.name for s in open_path(tmp_path)] == ["b", "a"]
    assert detect_layout(tmp_path) == "dataset"


def test_list_file_comments_blank_lines_and_faults(tiny_sequence: Make, tmp_path: Path) -> None:
    tiny_sequence("a")
    (tmp_path / "list.txt").write_text("# sequences\n\na\n  \n")
    assert read_dataset_list(tmp_path) == ["a"]
    (tmp_path / "list.txt").write_text("a\nmissing\n")
    with pytest.raises(DatasetError, match=r"list\.txt: line 2: sequence folder .*missing"):
        read_dataset_list(tmp_path)
    (tmp_path / "list.txt").write_text("a\na\n")
    with pytest.raises(DatasetError, match=r"list\.txt: line 2: 'a' already listed \(line 1\)"):
        read_dataset_list(tmp_path)
    (tmp_path / "list.txt").unlink()
    with pytest.raises(DatasetError, match=r"list\.txt: file not found"):
        read_dataset(tmp_path)


def test_write_dataset_list_refuses_bad_names(tiny_sequence: Make, tmp_path: Path) -> None:
    tiny_sequence("a")
    for names, message in (
        (["a", "a"], "listed twice"),
        (["nope"], "does not exist"),
        ([" a"], "invalid sequence name"),
    ):
        with pytest.raises(ValueError, match=message):
            write_dataset_list(tmp_path, names)


def test_a_bad_sequence_in_a_dataset_names_its_file(tiny_sequence: Make, tmp_path: Path) -> None:
    tiny_sequence("a")
    p = tiny_sequence("b")
    (p / "tir" / "000001.png").unlink()
    write_dataset_list(tmp_path, ["a", "b"])
    with pytest.raises(DatasetError, match=r"b/tir/000001\.png: frame 1 missing"):
        read_dataset(tmp_path)


def test_detect_layout(tmp_path: Path, tiny_sequence: Make) -> None:
    assert detect_layout(tiny_sequence()) == "tirdtrack"
    for layout, dirs, files in (
        ("rgbt234", ["infrared", "visible"], ["infrared.txt"]),
        ("depthtrack", ["color", "depth"], ["groundtruth.txt"]),
        ("lsotb", ["img"], ["groundtruth_rect.txt"]),
        ("got10k", [], ["groundtruth.txt", "absence.label"]),
    ):
        root = tmp_path / layout
        for d in dirs:
            (root / d).mkdir(parents=True)
        root.mkdir(exist_ok=True)
        for f in files:
            (root / f).write_text("")
        assert detect_layout(root) == layout
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match=r"empty: no known layout: expected meta\.json"):
        detect_layout(tmp_path / "empty")
    with pytest.raises(DatasetError, match="not a folder"):
        detect_layout(tmp_path / "absent")
    with pytest.raises(DatasetError, match=r"looks like a folder of sequences: list them in"):
        detect_layout(tmp_path)  # holds sequence folders but no list.txt


def test_open_sequence_refuses_a_dataset(tiny_sequence: Make, tmp_path: Path) -> None:
    tiny_sequence("a")
    write_dataset_list(tmp_path, ["a"])
    with pytest.raises(DatasetError, match="is a dataset"):
        open_sequence(tmp_path)


def test_sample_indices() -> None:
    np.testing.assert_array_equal(sample_indices(10, 4), [0, 3, 6, 9])
    np.testing.assert_array_equal(sample_indices(3, 8), [0, 1, 2])
    np.testing.assert_array_equal(sample_indices(1, 4), [0])
    assert sample_indices(0, 4).size == 0


def test_summary_values_are_hand_checkable(tmp_path: Path) -> None:
    # Depth frame i has returns in exactly i + 1 of the 12 rows → fill (i + 1) / 12.
    depth = []
    for i in range(N):
        d = np.zeros((H, W), dtype=np.float32)
        d[: i + 1] = 2.5
        depth.append(d)
    gt = tiny_data()["gt_xywh"]
    p = write_sequence(tmp_path / "s", tiny_meta("s"), gt, tiny_data()["tir"], depth)
    s = summarize_sequence(open_sequence(p), n_sample=3)  # frames 0, 2, 4 → rows 1, 3, 5
    assert s.sampled_frames == (0, 2, 4)
    assert s.depth_fill == pytest.approx((1 + 3 + 5) / 3 / H)
    assert (s.n_frames, s.width, s.height, s.fps) == (N, W, H, 12.5)
    assert s.n_absent == 1 and s.modalities == ("tir", "depth")
    assert s.box_wh_min == (1e-3, 3.0) and s.box_wh_max == (5.0, 7.0)
    text = format_summary(s)
    assert "frames      5" in text and "16x12" in text and "25.0 % of pixels" in text
    assert "1 frames (20.0 %)" in text and "indoor, dark" in text


def test_a_list_may_name_foreign_sequences(tmp_path: Path) -> None:
    # GOT-10k splits ship list.txt; their sequence folders open through layout detection.
    from tirdtrack.io.images import write_image

    for name in ("GOT-10k_Val_000001", "GOT-10k_Val_000002"):
        (tmp_path / name).mkdir()
        for i in range(3):
            write_image(tmp_path / name / f"{i + 1:08d}.jpg", np.zeros((8, 10, 3), np.uint8))
        (tmp_path / name / "groundtruth.txt").write_text("1,1,2,2\n1,1,2,2\n1,1,2,2\n")
    (tmp_path / "list.txt").write_text("GOT-10k_Val_000001\nGOT-10k_Val_000002\n")
    seqs = open_path(tmp_path)
    assert [s.meta.provenance["layout"] for s in seqs] == ["got10k", "got10k"]
    assert seqs[1].load("rgb", 2).shape == (8, 10, 3)

"""Result files: exact round trip, and malformed files stop with the file and line named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io import DatasetError
from tirdtrack.io.results import (
    SequenceResult,
    has_results,
    list_results,
    read_boxes,
    read_results,
    read_values,
    result_paths,
    write_results,
)


def _result(n: int = 5) -> SequenceResult:
    rng = np.random.default_rng(0)
    boxes = np.c_[rng.uniform(0, 200, (n, 2)), rng.uniform(1, 50, (n, 2))]
    boxes[1, 2] = 0.0  # zero size is legal (TPT-Bench writes 0,0,0,0 for "absent")
    rng_m = rng.uniform(1, 10, n)
    rng_m[2] = np.nan
    return SequenceResult(
        boxes, rng.random(n), rng.uniform(0.01, 0.1, n), rng_m, rng.uniform(-0.5, 0.5, n)
    )


def test_round_trip_is_exact(tmp_path: Path) -> None:
    res = _result()
    write_results(tmp_path, "seqA", res)
    back = read_results(tmp_path, "seqA", n_frames=5)
    np.testing.assert_array_equal(back.boxes_xywh, res.boxes_xywh)
    np.testing.assert_array_equal(back.confidence, res.confidence)
    np.testing.assert_array_equal(back.time_s, res.time_s)
    np.testing.assert_array_equal(back.range_m, res.range_m)  # nan == nan here
    np.testing.assert_array_equal(back.bearing_rad, res.bearing_rad)
    assert has_results(tmp_path, "seqA", 5) and not has_results(tmp_path, "seqA", 6)
    assert list_results(tmp_path) == ["seqA"]
    assert not list(tmp_path.glob(".*tmp*"))  # temporary files renamed away


def test_companions_are_optional(tmp_path: Path) -> None:
    write_results(tmp_path, "b", SequenceResult(np.ones((3, 4))))
    back = read_results(tmp_path, "b")
    assert back.confidence is None and back.time_s is None and back.range_m is None


def test_reads_pytracking_tabs_and_vot_empty_confidence(tmp_path: Path) -> None:
    (tmp_path / "s.txt").write_text("1\t2\t3\t4\n5\t6\t7\t8\n")
    (tmp_path / "s_confidence.value").write_text("\n0.25\n")
    back = read_results(tmp_path, "s")
    np.testing.assert_array_equal(back.boxes_xywh, [[1, 2, 3, 4], [5, 6, 7, 8]])
    np.testing.assert_array_equal(back.confidence, [0.0, 0.25])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1,2,3,4\n1,2,3,4\n", r"s\.txt: 2 lines for 3 frames"),
        ("1,2,3,4\nnan,nan,nan,nan\n1,2,3,4\n", r"s\.txt: line 2 \(frame 1\).*not finite"),
        ("1,2,3,4\n1,2,3,4\n1,2,-3,4\n", r"s\.txt: line 3 \(frame 2\).*negative width"),
        ("1,2,3,4\n1,2,3\n1,2,3,4\n", r"s\.txt: line 2: expected 4 value"),
        ("1,2,3,4\n1,2,x,4\n1,2,3,4\n", r"s\.txt: line 2: not a number"),
    ],
)
def test_malformed_box_file_names_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "s.txt").write_text(text)
    with pytest.raises(DatasetError, match=message):
        read_results(tmp_path, "s", n_frames=3)


def test_malformed_companions(tmp_path: Path) -> None:
    write_results(tmp_path, "s", SequenceResult(np.ones((3, 4))))
    paths = result_paths(tmp_path, "s")
    paths["confidence"].write_text("0.1\nnan\n0.3\n")
    with pytest.raises(DatasetError, match=r"s_confidence\.value: line 2 \(frame 1\)"):
        read_results(tmp_path, "s")
    paths["confidence"].write_text("0.1\n0.2\n")
    with pytest.raises(DatasetError, match=r"s_confidence\.value: 2 lines for 3 frames"):
        read_results(tmp_path, "s")
    paths["confidence"].unlink()
    paths["time"].write_text("0.1\n-0.2\n0.3\n")
    with pytest.raises(DatasetError, match=r"s_time\.txt: line 2 \(frame 1\)"):
        read_values(paths["time"], what="time")
    paths["time"].unlink()
    paths["range"].write_text("1,0\n-2,0\nnan,nan\n")
    with pytest.raises(DatasetError, match=r"s_range\.txt: line 2 \(frame 1\): negative range"):
        read_results(tmp_path, "s")


def test_missing_file_and_bad_writes(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="file not found"):
        read_boxes(tmp_path / "none.txt")
    with pytest.raises(DatasetError, match="not finite"):
        write_results(tmp_path, "w", SequenceResult(np.full((2, 4), np.nan)))
    with pytest.raises(ValueError, match="confidence has shape"):
        write_results(tmp_path, "w", SequenceResult(np.ones((2, 4)), confidence=np.ones(3)))
    assert not (tmp_path / "w.txt").exists()

"""Files the annotator writes: journal, keyframes, atomic ground truth, run cache, lock."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.annotate.state import Keyframe, Run, RunKey
from tirdtrack.annotate.store import (
    Journal,
    SequenceLock,
    backup_groundtruth,
    read_keyframes,
    read_tracks,
    write_groundtruth_atomic,
    write_keyframes,
    write_tracks,
)
from tirdtrack.io import DatasetError, read_groundtruth

EDITS = [
    {"rev": 1, "op": "set", "frame": 2, "box_xywh": [1.0, 2.0, 3.0, 4.0]},
    {"rev": 2, "op": "absent", "frame": 5},
    {"rev": 3, "op": "delete", "frame": 2},
]


def test_journal_round_trip_and_a_torn_last_line(tmp_path: Path, caplog) -> None:
    j = Journal(tmp_path / "j", n_frames=10, width=64, height=48)
    for e in EDITS:
        j.append(e)
    assert j.read() == EDITS
    with open(j.path, "ab") as f:
        f.write(b'{"rev": 4, "op": "se')  # the crash came mid-write
    with caplog.at_level(logging.WARNING):
        assert j.read() == EDITS
    assert "incomplete last line" in caplog.text
    j.path.write_bytes(b'{"rev": 1, "op": "set", "frame": 2, "box_xywh": [1,2,3,4]}\nnot json\n')
    with pytest.raises(DatasetError, match=r"j: line 2: not a JSON edit"):
        j.read()
    j.path.write_text('{"rev": 1, "op": "set", "frame": 12, "box_xywh": [1,2,3,4]}\n')
    with pytest.raises(DatasetError, match="line 1: frame 12 is not a frame index"):
        j.read()
    j.path.write_text('{"rev": 1, "op": "rename", "frame": 1}\n')
    with pytest.raises(DatasetError, match="op set, absent or delete"):
        j.read()


def test_journal_keep_after_drops_what_a_snapshot_holds(tmp_path: Path) -> None:
    j = Journal(tmp_path / "j", 10, 64, 48)
    for e in EDITS:
        j.append(e)
    j.keep_after(2)
    assert j.read() == EDITS[2:]
    j.keep_after(3)
    assert j.path.read_text() == ""


def test_keyframes_round_trip_and_refusals(tmp_path: Path) -> None:
    path = tmp_path / "keyframes.json"
    kfs = [Keyframe(7, None), Keyframe(1, (0.5, 1.0, 3.0, 4.0))]
    write_keyframes(path, "seq", 10, 4, kfs, {"tracker": "x"})
    got = read_keyframes(path, 10, 64, 48)
    assert got is not None and got.revision == 4
    assert got.keyframes == {1: Keyframe(1, (0.5, 1.0, 3.0, 4.0)), 7: Keyframe(7, None)}
    assert '{"frame": 1, "box_xywh": [0.5, 1.0, 3.0, 4.0]}' in path.read_text()
    with pytest.raises(DatasetError, match="written for 10 frames, the sequence has 11"):
        read_keyframes(path, 11, 64, 48)
    path.write_text(
        '{"format": "tirdtrack-keyframes", "n_frames": 10, "revision": 1, '
        '"keyframes": [{"frame": 1, "absent": true}, {"frame": 1, "absent": true}]}'
    )
    with pytest.raises(DatasetError, match="frame 1 listed twice"):
        read_keyframes(path, 10, 64, 48)
    path.write_text("{oops")
    with pytest.raises(DatasetError, match="invalid JSON at line 1"):
        read_keyframes(path, 10, 64, 48)
    assert read_keyframes(tmp_path / "none.json", 10, 64, 48) is None


def test_groundtruth_is_replaced_atomically(tmp_path: Path) -> None:
    path = tmp_path / "groundtruth.txt"
    boxes = np.array([[1, 2, 3, 4], [np.nan] * 4, [0.1, 0.2, 10.5, 7]])
    write_groundtruth_atomic(path, boxes)
    assert path.read_text() == "1,2,3,4\nnan,nan,nan,nan\n0.1,0.2,10.5,7\n"
    np.testing.assert_array_equal(read_groundtruth(path, 3), boxes)
    with pytest.raises(ValueError, match="non-positive width"):
        write_groundtruth_atomic(path, np.array([[1, 2, -3, 4]]))
    # the refused write left the earlier file and no temporary file behind
    assert path.read_text().startswith("1,2,3,4\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["groundtruth.txt"]


def test_backup_keeps_earlier_boxes_once(tmp_path: Path) -> None:
    gt = tmp_path / "groundtruth.txt"
    gt.write_text("nan,nan,nan,nan\nnan,nan,nan,nan\n")
    assert backup_groundtruth(tmp_path) is None  # nothing worth keeping
    gt.write_text("1,2,3,4\n")
    assert backup_groundtruth(tmp_path) == tmp_path / "groundtruth.orig.txt"
    gt.write_text("5,6,7,8\n")
    assert backup_groundtruth(tmp_path) is None
    assert (tmp_path / "groundtruth.orig.txt").read_text() == "1,2,3,4\n"


def test_run_cache_round_trip_and_invalidation(tmp_path: Path, caplog) -> None:
    path = tmp_path / "tracks.npz"
    key = RunKey(3, -1, (1.0, 2.0, 3.0, 4.0))
    run = Run(key, np.array([[1.0, 2, 3, 4], [2.0, 2, 3, 4]]), np.array([0.5, 0.25]), 2)
    write_tracks(path, "net|abc", [run])
    got = read_tracks(path, "net|abc", 10)
    assert list(got) == [key]
    np.testing.assert_array_equal(got[key].boxes_xywh, run.boxes_xywh)
    assert got[key].done == 2 and got[key].at(1)[1] == 0.25
    assert read_tracks(path, "net|other-weights", 10) == {}
    assert read_tracks(path, "net|abc", 2) == {}  # the run would reach past the sequence
    path.write_bytes(b"garbage")
    with caplog.at_level(logging.WARNING):
        assert read_tracks(path, "net|abc", 10) == {}
    assert "unreadable run cache" in caplog.text


def test_sequence_lock_is_exclusive(tmp_path: Path) -> None:
    a, b = SequenceLock(tmp_path), SequenceLock(tmp_path)
    a.acquire()
    with pytest.raises(ValueError, match=r"already being annotated .* \(pid \d+\)"):
        b.acquire()
    a.release()
    b.acquire()
    b.release()
    assert not (tmp_path / ".annotate.lock").exists()

"""The session: tracking in the background, re-tracking only what an edit changes, durability."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.annotate.store import JOURNAL_FILE, KEYFRAMES_FILE
from tirdtrack.io import read_groundtruth

from .conftest import IndexTracker, idle, wait_until

BOX = [12.0, 10.0, 8.0, 20.0]


def index_box(i: int) -> list[float]:
    return [10.0 + i, 10.0, 8.0, 20.0]


def test_one_keyframe_fills_every_frame_and_saves_the_project_format(tiny, make_session) -> None:
    s = make_session(tiny)
    s.set_keyframe(0, 2, BOX)
    wait_until(idle(s))
    m = s.merged(0)
    assert m.status == "ttK" + "t" * 17
    # frames 0, 1 from the backward run, 3..19 from the forward run: the tracker's boxes
    expected = np.array([index_box(i) for i in range(20)])
    expected[2] = BOX
    np.testing.assert_array_equal(m.boxes_xywh, expected)
    (gt_path,) = s.save()
    np.testing.assert_array_equal(read_groundtruth(gt_path, 20), expected)
    data = json.loads((tiny / KEYFRAMES_FILE).read_text())
    assert data["keyframes"] == [{"frame": 2, "box_xywh": BOX}]
    assert data["revision"] == 1 and (tiny / JOURNAL_FILE).read_text() == ""
    # the ground truth that was there before (the writer's) is kept once
    assert (tiny / "groundtruth.orig.txt").is_file()


def test_a_correction_retracks_only_the_span_between_its_neighbours(tiny, make_session) -> None:
    tracker = IndexTracker()
    s = make_session(tiny, tracker, start=False)
    s.set_keyframe(0, 0, index_box(0))
    s.set_keyframe(0, 19, index_box(19))
    s.start()
    wait_until(idle(s))
    assert s.progress()["frames_tracked"] == 18 + 18  # 0 → 18 forward, 19 → 1 backward
    tracker.seen.clear()
    tracker.inits.clear()
    s.set_keyframe(0, 10, index_box(10))
    wait_until(idle(s))
    # 0 → 9 and 19 → 11 are prefixes of the runs that covered the span: only 10 → 1
    # backward (9 frames) and 10 → 18 forward (8 frames) are new
    assert s.progress()["frames_tracked"] == 36 + 17
    assert sorted(tracker.seen) == list(range(1, 10)) + list(range(11, 19))
    assert tracker.inits == [10, 10]
    assert s.merged(0).status == "K" + "t" * 9 + "K" + "t" * 8 + "K"


def test_an_unneeded_run_stops_and_a_grown_need_continues_it(tiny, make_session) -> None:
    tracker = IndexTracker()
    s = make_session(tiny, tracker, start=False)
    s.set_keyframe(0, 0, index_box(0))
    s.set_keyframe(0, 10, index_box(10))
    s.start()
    wait_until(idle(s))
    # newest need first: 10 forward, 10 backward, then 0 forward (stopping at 9)
    assert tracker.inits == [10, 10, 0]
    before = s.progress()["frames_tracked"]
    s.delete_keyframe(0, 10)
    wait_until(idle(s))
    # the tracker still held run 0's state at frame 9: it goes on without a new start
    assert tracker.inits == [10, 10, 0]
    assert s.progress()["frames_tracked"] - before == 10
    np.testing.assert_array_equal(s.merged(0).boxes_xywh, [index_box(i) for i in range(20)])


def test_absent_keyframe_and_its_undo(tiny, make_session) -> None:
    s = make_session(tiny)
    s.set_keyframe(0, 0, index_box(0))
    s.set_keyframe(0, 12, None)
    wait_until(idle(s))
    m = s.merged(0)
    assert m.status == "K" + "t" * 11 + "X" + "a" * 7
    assert np.isnan(m.boxes_xywh[12:]).all()
    s.delete_keyframe(0, 12)
    wait_until(idle(s))
    assert s.merged(0).status == "K" + "t" * 19


@pytest.mark.parametrize(
    ("frame", "box", "fault"),
    [
        (20, BOX, "out of range"),
        (-1, BOX, "out of range"),
        (True, BOX, "out of range"),
        ("3", BOX, "out of range"),
        (3, [1, 2, 3], "4 numbers"),
        (3, [1, 2, 0, 4], "smaller than 1 px"),
    ],
)
def test_bad_edits_are_refused_and_not_journaled(tiny, make_session, frame, box, fault) -> None:
    s = make_session(tiny, start=False)
    with pytest.raises(ValueError, match=fault):
        s.set_keyframe(0, frame, box)
    with pytest.raises(ValueError, match="not a keyframe"):
        s.delete_keyframe(0, 4)
    with pytest.raises(KeyError, match="sequence 1 does not exist"):
        s.set_keyframe(1, 3, BOX)
    assert not (tiny / JOURNAL_FILE).exists() or (tiny / JOURNAL_FILE).read_text() == ""


def test_a_failing_run_is_reported_and_the_others_go_on(tiny, make_session) -> None:
    s = make_session(tiny, IndexTracker(fail_at=5), start=False)
    s.set_keyframe(0, 0, index_box(0))
    s.set_keyframe(0, 8, index_box(8))
    s.start()
    wait_until(idle(s))
    p = s.progress()
    assert "planted failure on frame 5" in p["sequences"][0]["error"]
    m = s.merged(0)
    # 8 → 1 backward failed at 5 after tracking 7, 6; 0 → 7 forward failed at 5 after 1..4;
    # 8 → 19 forward is complete
    assert m.status[9:] == "t" * 11
    assert not np.isnan(m.boxes_xywh[[1, 4, 6, 7]]).any()
    assert m.status[5] == "p" and np.isnan(m.boxes_xywh[5]).all()
    # the edit that changes the failed run's key clears the error
    s.set_keyframe(0, 5, index_box(5))
    assert s.progress()["sequences"][0]["error"] is None


def test_concurrent_edits_all_land_in_order(tiny, make_session) -> None:
    s = make_session(tiny)
    errors: list[BaseException] = []

    def edit(k: int) -> None:
        try:
            for j in range(10):
                s.set_keyframe(0, (k * 10 + j) % 20, [1.0 + k, 2.0 + j, 5.0, 5.0])
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=edit, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    lines = (tiny / JOURNAL_FILE).read_text().splitlines()
    revs = [json.loads(x)["rev"] for x in lines]
    assert revs == list(range(1, 61))
    assert s.progress()["sequences"][0]["revision"] == 60


CHILD = textwrap.dedent(
    """
    import sys, time
    sys.path.insert(0, {tests!r})
    from annotate.conftest import IndexTracker
    from tirdtrack.annotate.session import AnnotationSession, TrackerChoice
    from tirdtrack.io import open_sequence
    s = AnnotationSession([open_sequence({folder!r})], [TrackerChoice("i", IndexTracker(), "i")])
    s.set_keyframe(0, 3, [13.0, 10.0, 8.0, 20.0])
    s.set_keyframe(0, 9, None)
    s.set_keyframe(0, 15, [25.0, 10.0, 8.0, 20.0])
    s.delete_keyframe(0, 15)
    s.set_keyframe(0, 6, [16.0, 11.0, 8.0, 20.0])
    print("edited", flush=True)
    time.sleep(60)
    """
)


def test_killed_server_loses_no_acknowledged_edit(tiny, make_session) -> None:
    tests = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD.format(tests=tests, folder=str(tiny))],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "edited"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert not (tiny / KEYFRAMES_FILE).exists()  # nothing was saved: only the journal holds it
    s = make_session(tiny, start=False)
    got = {k.frame: k.box_xywh for k in s.keyframes(0)}
    assert got == {3: (13.0, 10.0, 8.0, 20.0), 6: (16.0, 11.0, 8.0, 20.0), 9: None}
    assert s.progress()["sequences"][0]["revision"] == 5
    s.close()
    assert json.loads((tiny / KEYFRAMES_FILE).read_text())["revision"] == 5


def test_a_second_annotator_on_the_same_folder_is_refused(tiny, make_session) -> None:
    make_session(tiny, start=False)
    with pytest.raises(ValueError, match="already being annotated"):
        make_session(tiny, start=False)


def test_restart_reuses_the_run_cache(tiny, make_session) -> None:
    tracker = IndexTracker()
    s = make_session(tiny, tracker)
    s.set_keyframe(0, 4, index_box(4))
    wait_until(idle(s))
    s.close()
    again = IndexTracker()
    s2 = make_session(tiny, again)
    wait_until(idle(s2))
    assert again.seen == [] and s2.merged(0).status == "ttttK" + "t" * 15

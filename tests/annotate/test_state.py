"""Keyframes → runs → one box per frame: the merge rules, hand-computed."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.annotate.state import (
    Keyframe,
    MergeConfig,
    Run,
    RunKey,
    RunNeed,
    check_box,
    merge,
    needed_runs,
)

A = (0.0, 0.0, 10.0, 10.0)
B = (2.0, 0.0, 10.0, 10.0)  # IoU with A = 80 / 120 = 0.667: they agree
FAR = (50.0, 0.0, 10.0, 10.0)  # IoU with A = 0: they disagree


def kfs(*items: tuple[int, tuple[float, ...] | None]) -> dict[int, Keyframe]:
    return {f: Keyframe(f, box) for f, box in items}  # type: ignore[arg-type]


def constant_run(start: int, direction: int, box: tuple[float, ...], n: int, score=1.0) -> Run:
    """A run that saw the keyframe box on every frame (what the identity tracker gives)."""
    key = RunKey(start, direction, box)  # type: ignore[arg-type]
    return Run(key, np.tile(np.array(box), (n, 1)), np.full(n, score), n)


def test_needed_runs_stop_at_the_neighbouring_keyframes_and_respect_absence() -> None:
    n = 12
    needs = needed_runs(kfs((2, A), (6, B), (9, None)), n)
    assert needs == [
        RunNeed(RunKey(2, -1, A), 0),
        RunNeed(RunKey(2, +1, A), 5),
        RunNeed(RunKey(6, -1, B), 3),
        RunNeed(RunKey(6, +1, B), 8),
    ]
    assert [nd.length for nd in needs] == [2, 3, 3, 2]
    # after an absent keyframe the target is absent: no backward run enters that span
    assert needed_runs(kfs((3, None), (7, A)), n) == [RunNeed(RunKey(7, +1, A), 11)]
    # adjacent keyframes leave nothing to track between them; none at all needs nothing
    assert needed_runs(kfs((0, A), (1, B)), 2) == []
    assert needed_runs({}, 5) == []


def test_agreeing_runs_blend_by_distance_to_their_keyframes() -> None:
    keys = kfs((0, A), (4, B))
    runs = {
        RunKey(0, 1, A): constant_run(0, 1, A, 3),
        RunKey(4, -1, B): constant_run(4, -1, B, 3),
    }
    m = merge(keys, runs, 5)
    # w = (4 - f) / 4 of the forward box: x = 2 (1 - w) = 0.5, 1.0, 1.5
    np.testing.assert_allclose(m.boxes_xywh[:, 0], [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(m.boxes_xywh[:, 2:], 10.0)
    assert m.status == "KtttK"
    assert m.low_frames().tolist() == []


def test_disagreeing_runs_take_the_nearer_keyframe_and_flag_the_frame() -> None:
    keys = kfs((0, A), (4, FAR))
    runs = {
        RunKey(0, 1, A): constant_run(0, 1, A, 3),
        RunKey(4, -1, FAR): constant_run(4, -1, FAR, 3),
    }
    m = merge(keys, runs, 5)
    # frames 1 and 2 are at least as near keyframe 0 (a tie goes forward), frame 3 nearer 4
    np.testing.assert_allclose(m.boxes_xywh[:, 0], [0.0, 0.0, 0.0, 50.0, 50.0])
    assert m.status == "KlllK"
    assert m.low_frames().tolist() == [1, 2, 3]


def test_low_scores_flag_frames_and_the_threshold_is_configurable() -> None:
    keys = kfs(
        (0, A),
    )
    runs = {RunKey(0, 1, A): constant_run(0, 1, A, 2, score=0.15)}
    assert merge(keys, runs, 3).status == "Kll"
    assert merge(keys, runs, 3, MergeConfig(low_score=0.1)).status == "Ktt"


def test_open_ends_absence_and_pending_frames() -> None:
    keys = kfs((2, A), (5, None), (7, B))
    partial = constant_run(7, -1, B, 0)  # nothing tracked yet
    runs = {
        RunKey(2, -1, A): constant_run(2, -1, A, 2),  # frames 1, 0
        RunKey(2, 1, A): constant_run(2, 1, A, 1),  # only frame 3 of 3, 4
        RunKey(7, 1, B): constant_run(7, 1, B, 2),  # frames 8, 9
        RunKey(7, -1, B): partial,  # not needed: the span 5..7 follows an absent keyframe
    }
    m = merge(keys, runs, 10)
    assert m.status == "ttKtpXaKtt"
    assert np.isnan(m.boxes_xywh[4]).all() and np.isnan(m.boxes_xywh[5:7]).all()
    np.testing.assert_allclose(m.boxes_xywh[[0, 1, 3]], np.tile(A, (3, 1)))
    np.testing.assert_allclose(m.boxes_xywh[[8, 9]], np.tile(B, (2, 1)))
    # before a first keyframe that says "absent" the target is absent too
    assert merge(kfs((1, None), (3, A)), {}, 4).status == "aXaK"
    assert merge({}, {}, 3).status == "---"


def test_one_side_tracked_between_box_keyframes_is_shown_but_pending() -> None:
    keys = kfs((0, A), (3, B))
    runs = {RunKey(0, 1, A): constant_run(0, 1, A, 2)}
    m = merge(keys, runs, 4)
    assert m.status == "KppK"
    np.testing.assert_allclose(m.boxes_xywh[1:3], np.tile(A, (2, 1)))


def test_run_is_a_growing_prefix() -> None:
    run = Run(RunKey(5, -1, A))
    for j in range(3):
        run.append(np.array([j, 0, 1, 1.0]), 0.5, capacity=2)
    assert run.done == 3 and run.boxes_xywh.shape[0] >= 3
    assert [run.covers(f) for f in (6, 5, 4, 3, 2, 1)] == [False, False, True, True, True, False]
    assert run.at(2)[0][0] == 2.0 and run.at(4)[0][0] == 0.0
    assert run.satisfies(RunNeed(run.key, 2)) and not run.satisfies(RunNeed(run.key, 1))


@pytest.mark.parametrize(
    ("box", "fault"),
    [
        ([1, 2, 3], "4 numbers"),
        ([1, 2, float("nan"), 4], "non-finite"),
        ([1, 2, 0.5, 4], "smaller than 1 px"),
        ([100, 2, 3, 4], "outside"),
        ([-5, 2, 5, 4], "outside"),
        ("abcd", "4 numbers"),
    ],
)
def test_check_box_names_the_fault(box: object, fault: str) -> None:
    with pytest.raises(ValueError, match=fault):
        check_box(box, 64, 48, "seq: frame 3")  # type: ignore[arg-type]
    assert check_box([-2, -2, 5, 5], 64, 48, "x") == (-2.0, -2.0, 5.0, 5.0)


def test_smoothing_averages_jitter_keeps_motion_and_stops_at_disagreement() -> None:
    n = 7
    jitter = np.array([0.0, 1.0, -1.0, 1.0, -1.0, 1.0, 0.0])
    boxes = np.stack(
        [np.arange(n) * 2.0 + jitter, np.zeros(n), np.full(n, 10.0), np.full(n, 10.0)], axis=1
    )
    key = RunKey(0, 1, A)
    run = Run(key, boxes[1:], np.ones(n - 1), n - 1)
    m = merge(kfs((0, A)), {key: run}, n, MergeConfig(smooth_frames=3))
    # x = 2f + jitter; the 3-frame mean of 2f is 2f, of the jitter (0, +1, -1) 0, of
    # (+1, -1, +1) 1/3 and of (-1, +1, -1) -1/3
    np.testing.assert_allclose(m.boxes_xywh[1:6, 0], [2.0, 4 + 1 / 3, 6 - 1 / 3, 8 + 1 / 3, 10.0])
    assert m.boxes_xywh[6, 0] == 12.0  # the last frame has no neighbour after it: unchanged
    off = merge(kfs((0, A)), {key: run}, n, MergeConfig(smooth_frames=1))
    np.testing.assert_allclose(off.boxes_xywh[1:, 0], boxes[1:, 0])
    # low-confidence frames (two tracks meet) are neither smoothed nor averaged in
    far = {
        RunKey(0, 1, A): constant_run(0, 1, A, 3),
        RunKey(4, -1, FAR): constant_run(4, -1, FAR, 3),
    }
    np.testing.assert_allclose(
        merge(kfs((0, A), (4, FAR)), far, 5).boxes_xywh[:, 0], [0, 0, 0, 50, 50]
    )
    with pytest.raises(ValueError, match="odd"):
        MergeConfig(smooth_frames=2)

"""The live loop: the drop-stale policy on a fake clock, latencies, and real outputs."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.core.sequence import Frame, SequenceMeta
from tirdtrack.live.loop import follow
from tirdtrack.live.publish import FrameOutput, Publisher
from tirdtrack.live.sources import FrameSource, SourceItem
from tirdtrack.track.baselines import IdentityTracker


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


class CostlyTracker(IdentityTracker):
    """Takes ``cost_s`` of the fake clock per frame (initialisation included)."""

    def __init__(self, clock: FakeClock, cost_s: float) -> None:
        super().__init__()
        self.clock, self.cost_s = clock, cost_s
        self.seen: list[int] = []

    def _initialize(self, frame: Frame, box: np.ndarray) -> None:
        super()._initialize(frame, box)
        self.clock.t += self.cost_s
        self.seen.append(frame.index)

    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        self.clock.t += self.cost_s
        self.seen.append(frame.index)
        return super()._track(frame)


class TickSource(FrameSource):
    """``n`` frames 40 ms apart (25 Hz); counts the frames that were decoded."""

    def __init__(self, n: int) -> None:
        super().__init__(SequenceMeta("tick", n, 8, 6), "tick", np.array([1.0, 1.0, 3.0, 2.0]))
        self.n, self.loaded = n, []

    def items(self) -> Iterator[SourceItem]:
        for i in range(self.n):
            t = i * 40_000_000

            def load(i: int = i, t: int = t) -> Frame:
                self.loaded.append(i)
                return Frame(i, t, tir=np.zeros((6, 8), np.uint16))

            yield SourceItem(i, t, t, load)


class Keep(Publisher):
    name = "keep"

    def __init__(self) -> None:
        self.outs: list[FrameOutput] = []
        self.closed = False

    def publish(self, out: FrameOutput) -> None:
        self.outs.append(out)

    def close(self) -> None:
        self.closed = True


def test_a_slow_tracker_drops_stale_frames_and_never_builds_a_backlog() -> None:
    # 60 ms per frame at 25 Hz (hand-worked): frames 0, 1, 3, 4, 6, 7, 9 tracked, 2, 5, 8
    # dropped; latencies alternate 80 / 60 ms (arrival → end of tracking)
    clock = FakeClock()
    src, tracker, keep = TickSource(10), CostlyTracker(clock, 0.060), Keep()
    summary = follow(src, tracker, [keep], clock=clock, sleep=clock.sleep)
    assert tracker.seen == [0, 1, 3, 4, 6, 7, 9]
    assert src.loaded == tracker.seen  # dropped frames are never decoded
    assert (summary.frames, summary.dropped) == (7, 3)
    np.testing.assert_allclose(summary.latencies_ms, [80, 60, 80, 60, 80, 60], atol=1e-6)
    assert [o.index for o in keep.outs] == tracker.seen and keep.closed
    line = summary.as_json()
    assert line["frames"] == 7 and line["dropped"] == 3
    assert line["latency_ms_p50"] == pytest.approx(70.0)


def test_a_fast_tracker_keeps_every_frame_and_waits_for_each() -> None:
    clock = FakeClock()
    src, tracker = TickSource(6), CostlyTracker(clock, 0.010)
    summary = follow(src, tracker, clock=clock, sleep=clock.sleep)
    assert (summary.frames, summary.dropped) == (6, 0)
    np.testing.assert_allclose(summary.latencies_ms, [10.0] * 5, atol=1e-6)
    # real rate: the run lasts as long as the source (5 × 40 ms) plus the last frame's work
    assert summary.wall_s == pytest.approx(0.210)


def test_rate_zero_runs_flat_out_without_drops() -> None:
    clock = FakeClock()
    summary = follow(
        TickSource(10), CostlyTracker(clock, 0.060), rate=0, clock=clock, sleep=clock.sleep
    )
    assert (summary.frames, summary.dropped) == (10, 0)


def test_no_initial_box_is_a_clear_error() -> None:
    src = TickSource(3)
    src.init_box_xywh = None
    with pytest.raises(ValueError, match="--init-box"):
        follow(src, IdentityTracker())


def test_follow_publishes_positions_in_camera_and_robot_frames(sim_crossing: Path) -> None:
    from tirdtrack.live.sources import SequenceSource
    from tirdtrack.track.localize import localize

    src = SequenceSource(sim_crossing)
    keep = Keep()
    summary = follow(src, IdentityTracker(), [keep], rate=0, max_frames=5)
    assert summary.frames == 5 and summary.t_robot_cam_from == "rig"
    out = keep.outs[2]
    frame = src.seq.frame(out.index)
    loc = localize(out.box_xywh, frame.depth_m, src.meta.camera)
    # the published camera point is localize's own point; range and bearing agree with it
    np.testing.assert_allclose(out.xyz_cam, loc.xyz_cam, atol=1e-9)
    assert out.range_m == pytest.approx(np.linalg.norm(out.xyz_cam))
    # simulator rig: camera 1 m above the base, level: robot x = camera z, y = -x, z = 1 - y
    x, y, z = out.xyz_cam
    np.testing.assert_allclose(out.xyz_robot, [z, -x, 1.0 - y], atol=1e-9)

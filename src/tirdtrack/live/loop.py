"""The live loop of ``tirdtrack follow``: a source at its real rate, the newest frame tracked.

The source's arrival times are replayed on the wall clock (scaled by ``rate``; ``rate=0`` runs as
fast as possible and drops nothing, for offline use). Before tracking a frame the loop looks one
item ahead: if the next frame has already arrived, the current one is stale and is dropped
(counted, never decoded), so a slow frame never piles up a backlog — the tracker always works on
the newest frame, as a ROS subscriber with a queue of one does. Latency is measured from a
frame's arrival to the end of its tracking; publishing is timed as its own stage.

The tracker is started on the first frame with ``init_box_xywh`` (``--init-box``, else the
source's first ground-truth box).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tirdtrack.core.transforms import RigidTransform
from tirdtrack.track.base import Tracker

from .pose import robot_from_camera, target_xyz_cam
from .publish import FrameOutput, Publisher, StreamInfo
from .sources import FrameSource

__all__ = ["FollowSummary", "follow"]

log = logging.getLogger(__name__)


@dataclass
class FollowSummary:
    """What a run did. Times in ms: per-frame percentiles of each stage over tracked frames."""

    frames: int = 0
    dropped: int = 0
    latencies_ms: list[float] = field(default_factory=list)
    stages_ms: dict[str, list[float]] = field(default_factory=dict)
    wall_s: float = 0.0
    #: span of the source's arrival times that was played (first to last tracked frame)
    source_s: float = 0.0
    t_robot_cam_from: str = ""

    def add(self, stage: str, seconds: float) -> None:
        self.stages_ms.setdefault(stage, []).append(seconds * 1e3)

    def as_json(self) -> dict[str, Any]:
        """The one-line JSON ``follow`` prints: counts, latency and per-stage percentiles."""
        lat = np.asarray(self.latencies_ms, dtype=np.float64)

        def pct(a: np.ndarray, q: float) -> float | None:
            return round(float(np.percentile(a, q)), 3) if a.size else None

        out: dict[str, Any] = {
            "frames": self.frames,
            "dropped": self.dropped,
            "latency_ms_p50": pct(lat, 50),
            "latency_ms_p99": pct(lat, 99),
            "latency_ms_max": round(float(lat.max()), 3) if lat.size else None,
            "wall_s": round(self.wall_s, 3),
            "source_s": round(self.source_s, 3),
            "fps": round(self.frames / self.wall_s, 2) if self.wall_s > 0 else None,
            "T_robot_cam": self.t_robot_cam_from,
        }
        for stage, values in self.stages_ms.items():
            a = np.asarray(values)
            out[f"{stage}_ms_p50"] = pct(a, 50)
            out[f"{stage}_ms_p99"] = pct(a, 99)
        return out


def follow(
    source: FrameSource,
    tracker: Tracker,
    publishers: Sequence[Publisher] = (),
    init_box_xywh: np.ndarray | None = None,
    rate: float = 1.0,
    max_frames: int | None = None,
    T_robot_cam: RigidTransform | None = None,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> FollowSummary:
    """Track ``source`` live and publish every tracked frame.

    Args:
        source: a :class:`~tirdtrack.live.sources.FrameSource`.
        tracker: any :class:`~tirdtrack.track.base.Tracker` (``build_tracker``).
        publishers: outputs (started here, closed here even on error).
        init_box_xywh: the first frame's box; default the source's first ground-truth box.
        rate: replay speed (1 = recorded speed, 2 = twice as fast); 0 = as fast as possible
            with no drops.
        max_frames: stop after this many source frames (tracked + dropped).
        T_robot_cam: camera → robot base; default from the source (``pose.robot_from_camera``).
        clock, sleep: injected for tests (seconds).

    Raises:
        ValueError: no initial box, or a bad rate.
    """
    if not (rate >= 0 and math.isfinite(rate)):
        raise ValueError(f"follow: rate must be >= 0, got {rate}")
    box0 = init_box_xywh if init_box_xywh is not None else source.init_box_xywh
    if box0 is None:
        raise ValueError(
            f"{source.name}: no initial box: give --init-box x,y,w,h (the source has no "
            "ground-truth box)"
        )
    box0 = np.asarray(box0, dtype=np.float64)
    meta = source.meta
    T_rc, where = robot_from_camera(meta, T_robot_cam)
    summary = FollowSummary(t_robot_cam_from=where)
    info = StreamInfo(meta.width, meta.height, meta.camera, T_rc, source.name, tracker.name)
    started: list[Publisher] = []
    items = source.items()
    try:
        for pub in publishers:
            pub.start(info)
            started.append(pub)
        cur = next(items, None)
        if cur is None:
            raise ValueError(f"{source.name}: the source has no frames")
        t_first = last_ns = cur.arrival_ns
        wall0 = clock()

        def due(item: Any) -> float:
            return wall0 + (item.arrival_ns - t_first) * 1e-9 / rate if rate > 0 else clock()

        seen = 0
        first = True
        while cur is not None:
            if max_frames is not None and seen >= max_frames:
                break
            arrival = due(cur)
            wait = arrival - clock()
            if wait > 0:
                sleep(wait)
            nxt = next(items, None)
            # stale: a newer frame has arrived while this one waited (never the init frame)
            while rate > 0 and not first and nxt is not None and due(nxt) <= clock():
                summary.dropped += 1
                seen += 1
                if max_frames is not None and seen >= max_frames:
                    nxt = None
                    cur = None
                    break
                cur, nxt = nxt, next(items, None)
                arrival = due(cur)
            if cur is None:
                break
            last_ns = cur.arrival_ns
            seen += 1
            t0 = clock()
            frame = cur.load()
            t1 = clock()
            res = tracker.initialize(frame, box0, meta) if first else tracker.track(frame)
            t2 = clock()
            xyz_cam = (
                target_xyz_cam(res.box_xywh, res.range_m, meta.camera)
                if meta.camera is not None
                else np.full(3, np.nan)
            )
            xyz_robot = T_rc.apply(xyz_cam[None])[0]
            latency = (t2 - (arrival if rate > 0 else t0)) * 1e3
            out = FrameOutput(
                cur.index,
                frame.t_ns,
                res.box_xywh,
                res.score,
                res.range_m,
                res.bearing_rad,
                xyz_cam,
                xyz_robot,
                frame.tir if frame.tir is not None else np.zeros((meta.height, meta.width)),
                frame.depth_m,
                latency,
                tracked=True,
            )
            for pub in started:
                pub.publish(out)
            t3 = clock()
            if not first:  # the init frame encodes a template: not a tracking latency
                summary.latencies_ms.append(latency)
                summary.add("decode", t1 - t0)
                summary.add("track", t2 - t1)
                net_s = getattr(tracker, "last_net_time_s", None)
                if net_s is not None:
                    summary.add("network", float(net_s))
                summary.add("publish", t3 - t2)
            summary.frames += 1
            first = False
            cur = nxt
        summary.wall_s = clock() - wall0
        summary.source_s = (last_ns - t_first) * 1e-9
    finally:
        for pub in started:
            try:
                pub.close()
            except Exception:  # one failing output must not hide the others' data or the error
                log.exception("closing %s failed", pub.name)
    return summary

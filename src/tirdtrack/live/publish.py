"""What the live loop publishes per frame, and the publisher interface every output implements."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform

__all__ = ["FRAME_CAMERA", "FRAME_ROBOT", "FrameOutput", "Publisher", "StreamInfo"]

#: frame ids of the published data (ROS / Foxglove conventions)
FRAME_CAMERA = "thermal_optical"
FRAME_ROBOT = "base_link"


@dataclass(frozen=True)
class StreamInfo:
    """What every publisher needs to know once, before the first frame."""

    width: int
    height: int
    camera: PinholeCamera | None
    T_robot_cam: RigidTransform
    source: str
    tracker: str


@dataclass(frozen=True)
class FrameOutput:
    """One tracked frame.

    Attributes:
        index: the source's frame index; ``t_ns``: its sensor time (header stamp).
        box_xywh: ``(4,)`` pixels; ``score`` presence confidence in [0, 1].
        range_m, bearing_rad: as ``track.base.TrackResult`` (NaN without depth support).
        xyz_cam: ``(3,)`` m, camera optical frame; ``xyz_robot``: ``(3,)`` m, robot base frame
            (NaN without range).
        tir: the thermal frame ``(H, W)`` uint8/uint16; ``depth_m``: ``(H, W)`` float32 or None.
        latency_ms: arrival of the frame to the end of tracking (publishing is timed apart).
    """

    index: int
    t_ns: int
    box_xywh: np.ndarray
    score: float
    range_m: float
    bearing_rad: float
    xyz_cam: np.ndarray
    xyz_robot: np.ndarray
    tir: np.ndarray
    depth_m: np.ndarray | None
    latency_ms: float
    tracked: bool = True
    extra: dict[str, Any] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        """The plain-JSON view (NaN → null) that the JSON channels carry."""

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(float(v)) else None

        return {
            "index": int(self.index),
            "t_ns": int(self.t_ns),
            "box_xywh": [float(v) for v in self.box_xywh],
            "score": float(self.score),
            "range_m": num(self.range_m),
            "bearing_rad": num(self.bearing_rad),
            "xyz_cam": [num(v) for v in self.xyz_cam],
            "xyz_robot": [num(v) for v in self.xyz_robot],
            "latency_ms": float(self.latency_ms),
            "tracked": bool(self.tracked),
        }


class Publisher:
    """An output of the live loop: ``start(info)`` once, ``publish(out)`` per frame, ``close()``.

    ``publish`` runs on the loop's thread between frames, so it must be quick (it is timed as the
    ``publish`` stage); heavy work belongs in the library it hands the data to.
    """

    name = "publisher"

    def start(self, info: StreamInfo) -> None:
        self.info = info

    def publish(self, out: FrameOutput) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        """Flush and release; idempotent."""

"""The two-method tracker interface shared by the learned tracker and the classical baselines.

``initialize(frame, box_xywh, meta)`` once, then ``track(frame) -> TrackResult`` per frame
(pytracking's API). Every tracker reports a box that is finite and inside the image, a presence
score in ``[0, 1]`` and, when the frame carries depth and the sequence a camera, the target's range
and bearing from :func:`tirdtrack.track.localize.localize`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.sequence import Frame, SequenceMeta

from .localize import Localization, localize

__all__ = ["TrackResult", "Tracker"]


@dataclass(frozen=True)
class TrackResult:
    """One frame's output.

    Attributes:
        box_xywh: ``(4,)`` float64 pixels, finite, inside the image.
        score: presence confidence in ``[0, 1]`` (low = target lost or absent).
        range_m: metres from the camera to the target, NaN without depth support.
        bearing_rad: ``atan2(x, z)`` in the camera frame, positive to the right; NaN likewise.
    """

    box_xywh: np.ndarray
    score: float
    range_m: float = math.nan
    bearing_rad: float = math.nan


class Tracker(ABC):
    """Base class: holds the sequence context and turns a box into range and bearing.

    Subclasses implement :meth:`_initialize` and :meth:`_track`; ``modalities`` says which parts of
    a :class:`Frame` they read (the runner loads only those, plus depth for localisation).
    """

    #: short name used by the registry and in result folders
    name: str = "tracker"
    #: frame modalities the tracker reads
    modalities: tuple[str, ...] = ("tir",)

    def __init__(self) -> None:
        self.camera: PinholeCamera | None = None
        self.meta: SequenceMeta | None = None
        self.image_size: tuple[int, int] = (0, 0)

    def initialize(
        self, frame: Frame, box_xywh: np.ndarray, meta: SequenceMeta | None = None
    ) -> TrackResult:
        """Start tracking ``box_xywh`` (finite, ``w, h > 0``) in ``frame``.

        ``meta`` gives the camera (for range/bearing) and the thermal encoding; without it range
        and bearing are NaN. Returns the init frame's result (the given box, score 1).
        """
        box = np.asarray(box_xywh, dtype=np.float64).reshape(-1)
        if box.shape != (4,) or not np.all(np.isfinite(box)) or box[2] <= 0 or box[3] <= 0:
            raise ValueError(
                f"{self.name}: frame {frame.index}: initial box must be finite with w, h > 0, "
                f"got {box.tolist()}"
            )
        # the tracker's own modalities first, then whatever else the frame has
        image = next((frame[m] for m in (*self.modalities, *frame) if m in frame), None)
        if image is None:
            raise ValueError(f"{self.name}: frame {frame.index} carries no image")
        self.image_size = (int(image.shape[1]), int(image.shape[0]))
        self._check_depth(frame)
        self.meta = meta
        self.camera = meta.camera if meta is not None else None
        self._initialize(frame, box)
        return self._result(frame, box, 1.0)

    def track(self, frame: Frame) -> TrackResult:
        """Track one more frame; see :class:`TrackResult`."""
        self._check_depth(frame)
        box, score = self._track(frame)
        box = np.asarray(box, dtype=np.float64)
        if not np.all(np.isfinite(box)) or not math.isfinite(score):
            raise RuntimeError(
                f"{self.name}: frame {frame.index}: non-finite output {box}, {score}"
            )
        return self._result(frame, box, float(min(max(score, 0.0), 1.0)))

    def _check_depth(self, frame: Frame) -> None:
        # range, bearing and the net tracker's depth window index depth with image coordinates:
        # a map of another size would give wrong numbers silently
        depth = frame.depth_m
        width, height = self.image_size
        if depth is not None and depth.shape != (height, width):
            raise ValueError(
                f"{self.name}: frame {frame.index}: depth map has shape {depth.shape}, the "
                f"image is {height} x {width}; depth must be co-registered to the thermal image"
            )

    def _result(self, frame: Frame, box: np.ndarray, score: float) -> TrackResult:
        rng = bearing = math.nan
        if frame.depth_m is not None and self.camera is not None:
            loc = self._localize(frame, box)
            if loc.valid:
                rng, bearing = float(loc.range_m), float(loc.bearing_rad)
        return TrackResult(box.copy(), score, rng, bearing)

    def _localize(self, frame: Frame, box: np.ndarray) -> Localization:
        """Range and bearing of ``box`` (frames with depth, sequences with a camera only).

        Trackers that follow the target's depth override this to pass it as the prior.
        """
        assert frame.depth_m is not None and self.camera is not None
        return localize(box, frame.depth_m, self.camera)

    @abstractmethod
    def _initialize(self, frame: Frame, box_xywh: np.ndarray) -> None:
        """Set up state from the first frame and its box."""

    @abstractmethod
    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        """Return ``(box_xywh (4,), score)`` for ``frame``; the box must be finite."""


def clip_to_image(
    box_xywh: np.ndarray, width: int, height: int, min_size: float = 1.0
) -> np.ndarray:
    """Keep a box inside ``[0, W) × [0, H)`` with at least ``min_size`` px on each side."""
    x, y, w, h = (float(v) for v in box_xywh)
    w = min(max(w, min_size), float(width))
    h = min(max(h, min_size), float(height))
    x = min(max(x, 0.0), width - w)
    y = min(max(y, 0.0), height - h)
    return np.array([x, y, w, h], dtype=np.float64)

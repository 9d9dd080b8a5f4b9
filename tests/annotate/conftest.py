"""Small sequences on disk and deterministic trackers for the annotator's tests."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.annotate.session import AnnotationSession, SessionConfig, TrackerChoice
from tirdtrack.core.sequence import Frame, SequenceMeta
from tirdtrack.io import open_sequence, write_sequence
from tirdtrack.track.base import Tracker


def write_tiny(folder: Path, n: int = 20, width: int = 64, height: int = 48, depth: bool = True):
    """A sequence with a warm square walking right one pixel a frame (its box is the truth)."""
    rng = np.random.default_rng(0)
    tir, dep, gt = [], [], []
    for i in range(n):
        t = rng.integers(29000, 29100, size=(height, width)).astype(np.uint16)
        x0 = 10 + i
        t[10:30, x0 : x0 + 8] = 31000
        tir.append(t)
        d = np.zeros((height, width), np.float32)
        d[::3, ::2] = 6.0
        d[10:30:3, x0 : x0 + 8 : 2] = 3.0
        dep.append(d)
        gt.append([x0, 10, 8, 20])
    meta = SequenceMeta(name=folder.name, n_frames=n, width=width, height=height)
    write_sequence(folder, meta, np.array(gt, float), tir, dep if depth else None)
    return folder


class IndexTracker(Tracker):
    """Reports box ``(10 + i, 10, 8, 20)`` on frame ``i`` whatever the direction: forward and
    backward runs agree, so every merged box is known exactly; records the frames it saw."""

    name = "index"
    modalities = ("tir",)

    def __init__(self, fail_at: int | None = None) -> None:
        super().__init__()
        self.fail_at = fail_at
        self.inits: list[int] = []
        self.seen: list[int] = []

    def _initialize(self, frame: Frame, box_xywh: np.ndarray) -> None:
        self.inits.append(frame.index)

    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        if frame.index == self.fail_at:
            raise RuntimeError(f"planted failure on frame {frame.index}")
        self.seen.append(frame.index)
        return np.array([10.0 + frame.index, 10.0, 8.0, 20.0]), 0.9


def wait_until(cond: Callable[[], bool], timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise TimeoutError("condition not reached")
        time.sleep(0.01)


def idle(session: AnnotationSession) -> Callable[[], bool]:
    return lambda: not session.progress()["tracking"] and session.progress()["running"] is None


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    return write_tiny(tmp_path / "tiny")


@pytest.fixture
def make_session():
    made: list[AnnotationSession] = []

    def make(folder: Path, tracker: Tracker | None = None, start: bool = True, **cfg):
        tracker = tracker or IndexTracker()
        seq = open_sequence(folder)
        s = AnnotationSession(
            [seq], [TrackerChoice("index", tracker, "index-v1")], SessionConfig(**cfg)
        )
        if start:
            s.start()
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()

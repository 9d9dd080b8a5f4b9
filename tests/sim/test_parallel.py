"""Frames rendered by worker processes: the same files as in one process, in frame order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.sim.parallel import available_workers, map_frames
from tirdtrack.sim.scenarios import build_scenario
from tirdtrack.sim.simulator import Simulator
from tirdtrack.sim.writer import simulate_sequence


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


@pytest.mark.parametrize(
    ("scenario", "kw"), [("crossing", {"raw": True}), ("walk", {"tir": "agc"})]
)
def test_workers_write_byte_identical_sequences(tmp_path: Path, scenario: str, kw: dict) -> None:
    """Two and three workers (chunks starting mid-sweep, the AGC applied in the parent) write
    exactly the bytes one process writes: frames, raw streams, ground truth, per-frame arrays."""
    outs = {}
    for w in (1, 2, 3):
        out = tmp_path / f"w{w}" / "seq"
        simulate_sequence(out, scenario, 4, 40, workers=w, **kw)
        outs[w] = _files(out)
    assert len(outs[1]) > 80
    for w in (2, 3):
        assert outs[w].keys() == outs[1].keys()
        differ = [k for k in outs[1] if outs[w][k] != outs[1][k]]
        assert differ == []


def test_map_frames_keeps_frame_order_and_values() -> None:
    sim = Simulator(build_scenario("crossing", 2, 1.0), None, seed=2, agc=False)
    serial = list(map_frames(sim, 25, lambda f: (f.index, f.box_xywh.copy(), f.tir.sum()), 1))
    forked = list(map_frames(sim, 25, lambda f: (f.index, f.box_xywh.copy(), f.tir.sum()), 2))
    assert [r[0] for r in forked] == list(range(25))
    for a, b in zip(serial, forked, strict=True):
        np.testing.assert_array_equal(a[1], b[1])
        assert a[2] == b[2]


def test_a_failing_job_raises_in_the_parent() -> None:
    sim = Simulator(build_scenario("walk", 1, 1.0), None, seed=1, agc=False)

    def job(f):
        if f.index == 17:
            raise ValueError("frame 17 is bad")
        return f.index

    with pytest.raises(ValueError, match="frame 17 is bad"):
        list(map_frames(sim, 25, job, 2))


def test_available_workers_is_bounded() -> None:
    assert 1 <= available_workers() <= 4
    assert available_workers(cap=1) == 1

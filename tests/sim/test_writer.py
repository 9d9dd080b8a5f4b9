"""The written sequence folder holds exactly what the simulator rendered."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io.images import read_image
from tirdtrack.io.sequence_folder import read_sequence
from tirdtrack.sim.scenarios import build_scenario
from tirdtrack.sim.simulator import Rig, Simulator
from tirdtrack.sim.writer import DEPTH_TRUE_DIR, simulate_sequence


def test_written_frames_match_the_simulator(tmp_path: Path) -> None:
    rig = Rig(width=96, height=72)
    out = simulate_sequence(tmp_path / "seq", "crossing", 8, 4, rig=rig)
    seq = read_sequence(out)
    sim = Simulator(build_scenario("crossing", 8, 4 / rig.fps), rig, seed=8, agc=False)
    for f in sim.frames(4):
        np.testing.assert_array_equal(seq.load("tir", f.index), f.tir)
        d = seq.load("depth", f.index)
        np.testing.assert_allclose(
            d, np.rint(f.depth_m.astype(np.float64) / 0.001) * 0.001, atol=1e-6
        )
        true_mm = read_image(out / DEPTH_TRUE_DIR / f"{f.index:06d}.png")
        # exact rounding: a float32 times 1000 is exact in float64; beyond 65.5 m saturates
        ref = np.minimum(np.rint(f.depth_true_m.astype(np.float64) * 1000), 65535)
        np.testing.assert_array_equal(true_mm, ref.astype(np.uint16))
        np.testing.assert_array_equal(seq.gt_xywh[f.index], f.box_xywh)
        assert seq.per_frame["visible_px"][f.index] == f.visible_px
        assert seq.per_frame["visible_fraction"][f.index] == pytest.approx(f.visible_fraction)
    assert seq.meta.extra[DEPTH_TRUE_DIR]["scale_m"] == 0.001
    assert seq.meta.camera.width == 96 and seq.meta.fps == 25.0
    assert seq.meta.t_ns[:2] == (0, 40_000_000)


def test_existing_sequence_is_not_overwritten(tmp_path: Path) -> None:
    rig = Rig(width=64, height=48)
    simulate_sequence(tmp_path / "seq", "walk", 1, 1, rig=rig)
    with pytest.raises(ValueError, match="already holds"):
        simulate_sequence(tmp_path / "seq", "walk", 1, 1, rig=rig)


def test_suite_records_the_simulator_version(tmp_path: Path) -> None:
    from tirdtrack.sim import SIM_VERSION
    from tirdtrack.sim.writer import simulate_suite

    paths = simulate_suite(tmp_path / "suite", "val", 0, 1, 1, rig=Rig(width=64, height=48))
    assert (tmp_path / "suite" / "sim_version.txt").read_text() == f"{SIM_VERSION}\n"
    meta = read_sequence(paths[0]).meta
    assert meta.provenance["sim_version"] == SIM_VERSION


def test_agc_option_writes_the_8bit_video(tmp_path: Path) -> None:
    rig = Rig(width=64, height=48)
    out = simulate_sequence(tmp_path / "seq", "walk", 2, 3, rig=rig, tir="agc")
    seq = read_sequence(out)
    assert seq.meta.tir.bit_depth == 8 and seq.meta.tir.kind == "agc"
    sim = Simulator(build_scenario("walk", 2, 3 / rig.fps), rig, seed=2)
    for f in sim.frames(3):
        np.testing.assert_array_equal(seq.load("tir", f.index), f.agc)
    assert "--tir agc" in seq.meta.provenance["command"]
    with pytest.raises(ValueError, match="--tir 'x'"):
        simulate_sequence(tmp_path / "b", "walk", 2, 1, rig=rig, tir="x")


def test_others_boxes_from_the_id_buffer() -> None:
    from tirdtrack.sim.simulator import PERSON_ID0
    from tirdtrack.sim.writer import OTHER_MIN_PX, others_boxes

    ids = np.full((10, 12), 5, np.int32)  # static ids < PERSON_ID0
    ids[2:6, 1:3] = PERSON_ID0 + 4  # the target (k = 0): never listed
    ids[1:4, 5:9] = PERSON_ID0 + 100 + 2  # bystander 1: rows 1-3, cols 5-8, two parts
    ids[4, 7] = PERSON_ID0 + 100 + 7
    ids[9, 11] = PERSON_ID0 + 300  # bystander 3: one pixel, under OTHER_MIN_PX
    assert OTHER_MIN_PX > 1
    out = others_boxes(ids, 3)
    assert out.dtype == np.float32 and out.shape == (3, 4)
    np.testing.assert_array_equal(out[0], [5, 1, 4, 4])  # x, y, w, h
    assert np.isnan(out[1]).all() and np.isnan(out[2]).all()  # 2 out of view, 3 too small


def test_bystanders_are_written_as_others(tmp_path: Path) -> None:
    rig = Rig(width=96, height=72)
    out = simulate_sequence(tmp_path / "seq", "side_by_side", 2, 3, rig=rig)
    seq = read_sequence(out)
    sim = Simulator(build_scenario("side_by_side", 2, 3 / rig.fps), rig, seed=2, agc=False)
    from tirdtrack.sim.writer import others_boxes

    others = seq.per_frame["others_xywh"]
    assert others.shape == (3, len(sim.spec.scene.people) - 1, 4)
    for f in sim.frames(3):
        np.testing.assert_array_equal(others[f.index], others_boxes(f.ids, others.shape[1]))
    assert np.isfinite(others).any()  # the walker beside the target is in view
    assert "others_xywh" in seq.meta.extra["per_frame"]

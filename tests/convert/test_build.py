"""build_sequence end to end against the simulator: a bag of its sweeps gives its own depth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.convert.build import DepthOptions, bag_source, build_sequence
from tirdtrack.io.bags import write_bag
from tirdtrack.io.calibration import Calibration
from tirdtrack.io.pointcloud import PointCloud
from tirdtrack.io.sequence_folder import read_sequence

T0 = 1_700_000_000_000_000_000  # bags store unsigned stamps; the simulator starts at t = 0


def _simulated_bag(tmp_path: Path):  # type: ignore[no-untyped-def]
    from tirdtrack.sim.scenarios import build_scenario
    from tirdtrack.sim.simulator import Simulator

    sim = Simulator(build_scenario("walk", 4, 1.0), seed=4)
    n = 6
    frames = [sim.frame(i) for i in range(n)]
    L = sim.rig.lidar
    s0 = int(np.floor((frames[0].t_ns - L.sweep_ns / 2 - L.t0_ns) / L.sweep_ns)) - 1
    s1 = int(np.ceil((frames[-1].t_ns + L.sweep_ns / 2 - L.t0_ns) / L.sweep_ns)) + 1
    clouds = []
    for s in range(s0, s1 + 1):
        c = sim.pass_cloud(s)  # the sectors in view, per-point firing times
        clouds.append(PointCloud(c.xyz, c.intensity, c.ring, c.time_s, c.stamp_ns + T0))
    bag = write_bag(tmp_path / "sim.bag", clouds, [(f.t_ns + T0, f.tir) for f in frames])
    return sim, frames, bag


@pytest.mark.slow
def test_simulated_log_converts_to_the_simulators_depth(tmp_path: Path) -> None:
    sim, frames, bag = _simulated_bag(tmp_path)
    out = build_sequence(
        tmp_path / "seq",
        bag_source(bag),
        Calibration(sim.camera, sim.T_cam_lidar, 0),
        depth=DepthOptions(parallax_filter=sim.rig.parallax_filter),
    )
    seq = read_sequence(out)
    err = seq.per_frame["sync_error_ns"]
    for i, f in enumerate(frames):
        a, b = seq.frame(i).depth_m, f.depth_m
        both = (a > 0) | (b > 0)
        # Same points, same pixels, millimetre quantisation of the PNG.
        assert np.mean(np.abs(a[both] - b[both]) < 0.002) > 0.995
        # A 10 Hz LiDAR sweeps the view once per 100 ms: in-view points are within 50 ms.
        assert abs(err[i]) <= 50e6
    np.testing.assert_array_equal(seq.frame(2).tir, frames[2].tir)


@pytest.mark.slow
def test_completion_modes_complete_the_projected_depth(tmp_path: Path) -> None:
    from tirdtrack.convert.completion import beam_gap_px, complete_depth, complete_depth_guided

    sim, frames, bag = _simulated_bag(tmp_path)
    calib = Calibration(sim.camera, sim.T_cam_lidar, 0)
    seqs = {}
    for mode in ("sparse", "completed", "guided"):
        opts = DepthOptions(mode=mode, parallax_filter=sim.rig.parallax_filter)
        seqs[mode] = read_sequence(
            build_sequence(tmp_path / mode, bag_source(bag), calib, depth=opts)
        )
    assert seqs["sparse"].meta.depth_kind == "sparse"
    assert seqs["completed"].meta.depth_kind == seqs["guided"].meta.depth_kind == "completed"
    gap = beam_gap_px(sim.camera, DepthOptions().beam_spacing_deg)
    for i in (0, len(frames) - 1):
        sparse = seqs["sparse"].frame(i).depth_m
        tir = seqs["sparse"].frame(i).tir
        want = {
            "completed": complete_depth(sparse, beam_gap=gap),
            "guided": complete_depth_guided(sparse, tir, beam_gap=gap),
        }
        for mode, ref in want.items():
            got = seqs[mode].frame(i).depth_m
            # each mode is its completion of the very returns the sparse mode writes: the pipeline
            # completes metres, the reference the stored millimetres, so the 0.5 mm rounding is
            # carried through the interpolation weights (a few mm at depth edges, measured 0.5 %)
            err = np.abs(got - ref)
            assert np.mean(err <= 0.0015) > 0.99 and np.mean(err <= 0.01) > 0.999, mode
            assert (got > 0).sum() > 2 * (sparse > 0).sum(), mode
        assert not np.array_equal(
            seqs["completed"].frame(i).depth_m, seqs["guided"].frame(i).depth_m
        )

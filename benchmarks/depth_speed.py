"""Time LiDAR → depth for one VLP-16 sweep at 256×192 on one core.

Usage: ``python -m benchmarks.depth_speed [--repeats 100]``. Prints a Markdown table. The sweep is
a full 360° VLP-16 rotation at 10 Hz (≈29k points, ≈4k of them in the camera's 50° view; one row
also uses only the azimuth sectors overlapping the view) from the project simulator
(``tirdtrack.sim``, a room with the target person), projected with the simulator rig's
calibration (distortion, 10 cm LiDAR offset). OpenCV and NumPy are held to one thread. Each
figure is the best of 20 rounds of ``repeats`` calls (least disturbed by other jobs), as
wall-clock and as process CPU time.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import cv2

from tirdtrack.convert.completion import (
    beam_gap_px,
    complete_depth,
    complete_depth_guided,
    ip_basic_fast,
)
from tirdtrack.convert.projection import points_to_depth, project_points


def _best(fn, repeats: int, rounds: int = 20) -> tuple[float, float]:
    """Best-of-rounds seconds per call: (wall clock, this process's CPU time)."""
    wall = cpu = float("inf")
    for _ in range(rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(repeats):
            fn()
        wall = min(wall, (time.perf_counter() - t0) / repeats)
        cpu = min(cpu, (time.process_time() - c0) / repeats)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=100)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    from tirdtrack.sim.scenarios import build_scenario
    from tirdtrack.sim.simulator import Simulator

    sim = Simulator(build_scenario("walk", 3, 2.0), seed=3)
    cloud = sim.pass_cloud(5, full=True)
    # The same sweep cut to the azimuth sectors that overlap the camera's view (what a driver
    # configured with min/max angle, or the simulator's default pass, delivers).
    sector = sim.pass_cloud(5).xyz
    cam, T = sim.camera, sim.T_cam_lidar
    pts = cloud.xyz
    n_view = len(project_points(pts, cam, T))
    sparse = points_to_depth(pts, cam, T)
    guide = sim.frame(0).tir
    gap = beam_gap_px(cam)
    rows = [
        ("projection (z-buffer)", lambda: points_to_depth(pts, cam, T)),
        (
            "projection + parallax filter",
            lambda: points_to_depth(pts, cam, T, parallax_filter=True),
        ),
        ("completion (ours, complete_depth)", lambda: complete_depth(sparse, beam_gap=gap)),
        (
            "thermal-guided scanline completion (complete_depth_guided)",
            lambda: complete_depth_guided(sparse, guide, beam_gap=gap),
        ),
        (
            "completion, IP-Basic baseline (fast, Gaussian, extrapolate)",
            lambda: ip_basic_fast(sparse),
        ),
        (
            "**projection + completion (ours)**",
            lambda: complete_depth(points_to_depth(pts, cam, T), beam_gap=gap),
        ),
        (
            f"**projection + completion (ours), camera sectors only ({len(sector):,} points)**",
            lambda: complete_depth(points_to_depth(sector, cam, T), beam_gap=gap),
        ),
        (
            "projection + parallax filter + completion",
            lambda: complete_depth(
                points_to_depth(pts, cam, T, parallax_filter=True), beam_gap=gap
            ),
        ),
    ]
    print(
        f"One VLP-16 sweep: {len(pts):,} points, {n_view:,} pixels hit in {cam.width}x{cam.height} "
        f"({100 * n_view / (cam.width * cam.height):.1f} % fill); 1 thread.\n"
    )
    # CPU time is what one uncontended core would need; wall time includes waiting for the core
    # when other jobs share the machine (both are printed; they agree on an idle machine).
    print("| step | CPU ms / sweep | sweeps / s (CPU) | wall ms / sweep | sweeps / s (wall) |")
    print("|---|---:|---:|---:|---:|")
    for name, fn in rows:
        fn()
        wall, cpu = _best(fn, args.repeats)
        cells = [f"{cpu * 1e3:.3f}", f"{1.0 / cpu:,.0f}", f"{wall * 1e3:.3f}", f"{1.0 / wall:,.0f}"]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

"""Simulator throughput: frames/s of TIR + LiDAR + ground truth at 256×192, one core.

Measures the full per-frame pipeline (camera ray casting, thermal sensor model, AGC, ground truth,
VLP-16 sectors, sync and LiDAR → depth projection) on scenarios with two people, and a breakdown.
Writing PNGs is not included (that is io's cost, see benchmarks/io_speed.py). Prints a Markdown
table; CPU time is reported next to wall time because the machine may be shared.

``--whole`` instead times the whole command as a user runs it (``tirdtrack simulate --scenario S
--seed N --frames F --out DIR`` in a fresh process: start-up, imports, rendering and PNG writing
included), reporting the child's CPU time (user + sys) next to its wall time.

Usage: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/sim_speed.py [--frames 200] [--whole]``
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from tirdtrack.sim.scenarios import build_scenario
from tirdtrack.sim.simulator import Rig, Simulator


def _rate(fn, n: int) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return n / (time.perf_counter() - w), n / (time.process_time() - c)


def whole_command(n: int) -> None:
    """The CLI in a fresh process per sequence, one thread: CPU s and frames/s of CPU time."""
    env = dict(os.environ, OMP_NUM_THREADS="1", TORCH_NUM_THREADS="1")
    print(
        f"Whole command, {n} frames, one thread, load average {os.getloadavg()[0]:.2f} "
        f"({os.cpu_count()} cores visible)\n"
    )
    print("| sequence | people | wall s | CPU s (user + sys) | frames/s CPU | frames/s wall |")
    print("|---|---|---|---|---|---|")
    for name, seed in (("crossing", 1), ("walk", 1), ("side_by_side", 0)):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "tirdtrack.cli.main", "simulate", "--scenario", name]
            cmd += ["--seed", str(seed), "--frames", str(n), "--out", str(Path(tmp) / "seq")]
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            w = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            wall = time.perf_counter() - w
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        people = len(build_scenario(name, seed, n / 25).scene.people)
        print(
            f"| {name} seed {seed} | {people} | {wall:.1f} | {cpu:.2f} | {n / cpu:.1f} "
            f"| {n / wall:.1f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--whole", action="store_true", help="time the whole simulate command")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    n = args.frames
    if args.whole:
        whole_command(n)
        return
    print(
        f"CPU: {os.cpu_count()} cores visible, OpenCV threads 1, "
        f"load average {os.getloadavg()[0]:.2f}\n"
    )
    print("| scenario | people | floor mirror | frames/s wall | frames/s CPU | ms/frame CPU |")
    print("|---|---|---|---|---|---|")
    for name, seed in (
        ("crossing", 1),
        ("walk", 1),
        ("walk", 4),
        ("occlusion", 2),
        ("ego_motion", 3),
    ):
        spec = build_scenario(name, seed, n / 25 + 1)
        variants = (
            ("", Rig(), False),
            (" + AGC video", Rig(), True),
            (" without parallax filter", Rig(parallax_filter=False), False),
        )
        for rig_name, rig, agc in variants:
            if rig_name and name != "crossing":
                continue
            sim = Simulator(spec, rig, seed=seed, agc=agc)
            wall, cpu = _rate(lambda sim=sim: sum(1 for _ in sim.frames(n)), n)
            mirror = "yes" if "floor_reflection" in spec.tags else "no"
            print(
                f"| {name} (seed {seed}){rig_name} | {len(spec.scene.people)} | {mirror} | "
                f"{wall:.0f} | {cpu:.0f} | {1000 / cpu:.1f} |"
            )
    # Breakdown on the two-person crossing scenario.
    spec = build_scenario("crossing", 1, n / 25 + 1)
    sim = Simulator(spec, Rig(), seed=1)
    sim.frame(0)
    ts = [i / 25 for i in range(n)]
    _, cam = _rate(lambda: [sim.render_camera(t) for t in ts], n)
    c = sim.render_camera(0.0)
    rng = np.random.default_rng(0)
    _, sensor = _rate(
        lambda: [sim.rig.thermal.counts(c["L"], sim._fpn, sim._vig, rng) for _ in range(n)], n
    )
    _, lidar = _rate(
        lambda: [sim.lidar_sector(s, j) for s in range(100, 100 + n // 2) for j in sim.fov_sectors],
        n // 2,
    )
    print("\nBreakdown (crossing, CPU time):\n")
    print("| stage | ms |")
    print("|---|---|")
    print(f"| camera ray casting + shading + target masks, per frame | {1000 / cam:.2f} |")
    print(
        f"| thermal sensor (blur, vignetting, FPN, NETD, counts), per frame | {1000 / sensor:.2f} |"
    )
    print(
        f"| VLP-16 camera-field pass ({len(sim.fov_sectors)} sector(s)), per sweep = 2.5 frames "
        f"| {1000 / lidar:.2f} |"
    )


if __name__ == "__main__":
    main()

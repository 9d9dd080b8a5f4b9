"""Depth completion accuracy on simulated VLP-16 sweeps against the dense true depth.

Usage: ``python -m benchmarks.completion_accuracy [--frames 12] [--seed 0]``. Prints a Markdown
table. For every scenario of ``tirdtrack.sim`` (one sequence each, ``--frames`` frames spread over
3 s) the simulator's sparse depth (its synced, deskewed, parallax-filtered LiDAR projection) is
completed by the IP-Basic baseline (``fill_in_fast`` with its default KITTI kernels,
:func:`tirdtrack.convert.completion.ip_basic_fast`) and by the beam-aware pipeline
(:func:`tirdtrack.convert.completion.complete_depth`), and compared with ``depth_true_m`` on every
pixel that sees a surface (overall) and inside the target's ground-truth box. Pixels a method
leaves empty count as errors of the full true depth (nothing is excluded in its favour).
"""

from __future__ import annotations

import argparse

import numpy as np

from tirdtrack.convert.completion import (
    beam_gap_px,
    complete_depth,
    complete_depth_guided,
    ip_basic_fast,
)


def _errors(pred: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return (pred[mask] - truth[mask]).astype(np.float64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=12, help="frames per scenario")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from tirdtrack.sim.scenarios import SCENARIOS, build_scenario
    from tirdtrack.sim.simulator import Simulator

    methods = {
        "IP-Basic baseline (default kernels)": lambda d, g, gap: ip_basic_fast(d),
        "beam-aware morphological (complete_depth)": lambda d, g, gap: complete_depth(
            d, beam_gap=gap
        ),
        "scanline interpolation, no guide": lambda d, g, gap: complete_depth_guided(
            d, None, beam_gap=gap
        ),
        "scanline interpolation, thermal guide": lambda d, g, gap: complete_depth_guided(
            d, g, beam_gap=gap
        ),
    }
    acc: dict[str, dict[str, list[np.ndarray]]] = {m: {"all": [], "box": []} for m in methods}
    per_scn: dict[str, dict[str, float]] = {}
    n_frames = 0
    fill = []
    for k, name in enumerate(SCENARIOS):
        sim = Simulator(build_scenario(name, args.seed + k, 3.0), seed=args.seed + k)
        gap = beam_gap_px(sim.camera)
        idx = np.linspace(0, int(3.0 * sim.rig.fps) - 1, args.frames).astype(int)
        scn = {m: [] for m in methods}
        for i in idx:
            f = sim.frame(int(i))
            truth = f.depth_true_m
            surf = truth > 0
            fill.append(float((f.depth_m > 0).mean()))
            box = np.zeros_like(surf)
            if np.all(np.isfinite(f.box_xywh)):
                x, y, w, h = f.box_xywh
                box[int(y) : int(np.ceil(y + h)), int(x) : int(np.ceil(x + w))] = True
            box &= surf
            for m, fn in methods.items():
                pred = fn(f.depth_m, f.tir, gap)
                e = _errors(pred, truth, surf)
                acc[m]["all"].append(e)
                acc[m]["box"].append(_errors(pred, truth, box))
                scn[m].append(float(np.sqrt(np.mean(e**2))))
            n_frames += 1
        per_scn[name] = {m: float(np.mean(v)) for m, v in scn.items()}

    print(
        f"{n_frames} simulated frames ({len(SCENARIOS)} scenarios x {args.frames}), 256x192, "
        f"VLP-16 at 10 Hz; sparse fill {100 * np.mean(fill):.1f} % of pixels.\n"
    )
    print("| method | MAE (m) | RMSE (m) | MAE in target box (m) | RMSE in target box (m) |")
    print("|---|---:|---:|---:|---:|")
    rmse = {}
    for m in methods:
        a = np.concatenate(acc[m]["all"])
        b = np.concatenate(acc[m]["box"])
        rmse[m] = (np.sqrt(np.mean(a**2)), np.sqrt(np.mean(b**2)))
        print(
            f"| {m} | {np.mean(np.abs(a)):.3f} | {rmse[m][0]:.3f} | {np.mean(np.abs(b)):.3f} | "
            f"{rmse[m][1]:.3f} |"
        )
    names = list(methods)
    base = rmse[names[0]]
    print("\nRMSE reduction vs the baseline (overall / inside the target box):")
    for m in names[1:]:
        gain = [100 * (1 - rmse[m][j] / base[j]) for j in (0, 1)]
        print(f"- {m}: {gain[0]:.0f} % / {gain[1]:.0f} %")
    short = ["IP-Basic", "morphological", "scanline", "scanline + TIR"]
    print("\nRMSE (m) per scenario:\n")
    print("| scenario | " + " | ".join(short) + " |")
    print("|---|" + "---:|" * len(names))
    for name, v in per_scn.items():
        print(f"| {name} | " + " | ".join(f"{v[m]:.3f}" for m in names) + " |")


if __name__ == "__main__":
    main()

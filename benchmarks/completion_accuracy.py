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

from tirdtrack.convert.completion import beam_gap_px, complete_depth, ip_basic_fast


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
        "IP-Basic baseline (default kernels)": ip_basic_fast,
        "beam-aware completion (ours)": None,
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
                pred = fn(f.depth_m) if fn else complete_depth(f.depth_m, beam_gap=gap)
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
    base, ours = (rmse[m] for m in methods)
    print(
        f"\nRMSE reduction vs the baseline: {100 * (1 - ours[0] / base[0]):.0f} % overall, "
        f"{100 * (1 - ours[1] / base[1]):.0f} % inside the target box.\n"
    )
    print("| scenario | RMSE baseline (m) | RMSE ours (m) |")
    print("|---|---:|---:|")
    for name, v in per_scn.items():
        b, o = (v[m] for m in methods)
        print(f"| {name} | {b:.3f} | {o:.3f} |")


if __name__ == "__main__":
    main()

"""Time scoring 100 sequences × 1,000 frames with every metric (issue 7: ≤ 5 s).

Usage: ``python -m benchmarks.metrics_speed [--sequences 100] [--frames 1000] [--repeats 3]``.
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tirdtrack.eval.metrics import SequenceRun, score_tracker
from tirdtrack.eval.protocol import Protocol


def make_runs(n_seq: int, n_frames: int, seed: int = 0) -> list[SequenceRun]:
    rng = np.random.default_rng(seed)
    runs = []
    for s in range(n_seq):
        gt = np.c_[rng.uniform(0, 200, (n_frames, 2)), rng.uniform(10, 60, (n_frames, 2))]
        gt[rng.random(n_frames) < 0.05] = np.nan
        gt[0] = [100, 80, 30, 60]
        pred = np.nan_to_num(gt, nan=50.0) + rng.normal(0, 5, (n_frames, 4))
        pred[:, 2:] = np.abs(pred[:, 2:])
        conf = rng.random(n_frames)
        t = rng.uniform(0.01, 0.03, n_frames)
        runs.append(SequenceRun(f"s{s:03d}", gt, pred, 256, 192, conf, t))
    return runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sequences", type=int, default=100)
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    runs = make_runs(args.sequences, args.frames)
    rows = []
    for label, protocol in [
        ("default (VOT raster Pr/Re/F)", Protocol()),
        ("continuous IoU everywhere", Protocol(lt_iou="continuous")),
    ]:
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            score_tracker(runs, protocol)
            times.append(time.perf_counter() - t0)
        rows.append((label, min(times), float(np.median(times))))
    print(f"Scoring {args.sequences} sequences × {args.frames} frames (all metrics, one tracker)\n")
    print(f"| protocol | best of {args.repeats} (s) | median (s) |")
    print("|---|---|---|")
    for label, best, med in rows:
        print(f"| {label} | {best:.3f} | {med:.3f} |")


if __name__ == "__main__":
    main()

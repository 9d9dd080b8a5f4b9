"""Long-term tracking (issue 17): fit the presence calibration on val, and per-scenario tables.

``fit``: from a finished ``tirdtrack track`` run on VALIDATION sequences, fit the isotonic map raw
score → P(target visible and box IoU >= 0.5) (``tirdtrack.eval.calibration``), print its knots as
a ``--opt score_calibration=...`` value and as YAML, the ECE before and after, the VOT long-term
Pr / Re / F with the raw and the calibrated score, and draw the reliability diagram::

    python benchmarks/fit_longterm.py fit --dataset cache/sim/val --results res/val/tird \
        --png docs/img/presence_reliability.png

``table``: AO per scenario (the sequence name's suffix), overall AO / SR@0.5 / Pr / Re / F / fps
and the IoU of the first reported box (the start box: the ground truth, or the proposal chosen
by ``--init``) for several result folders on one dataset, as Markdown::

    python benchmarks/fit_longterm.py table --dataset cache/sim/test TIR-D=res/tird LT=res/tird_lt

``speed``: median time of a normal and of a re-detection frame (one thread) and the overall
frames/s of the tracker with the given options::

    python benchmarks/fit_longterm.py speed --model src/tirdtrack/assets/tird_fast.safetensors \
        --dataset cache/sim/test --opt redetect=true
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np


def _runs(dataset: Path, results: Path) -> list:
    from tirdtrack.eval.report import load_runs
    from tirdtrack.io.dataset import open_path

    return load_runs(results, open_path(dataset))


def _labels(run, iou_min: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(raw scores, right) of the frames after the initialisation frame."""
    from tirdtrack.core.boxes import box_iou

    gt = np.asarray(run.gt_xywh, dtype=np.float64)
    pred = np.asarray(run.pred_xywh, dtype=np.float64)
    vis = run.visible
    iou = np.zeros(len(gt))
    iou[vis] = box_iou(pred[vis], gt[vis])
    keep = np.arange(len(gt)) > run.init_index
    return np.asarray(run.confidence)[keep], (vis & (iou >= iou_min))[keep]


def _lt(runs) -> tuple[float, float, float]:
    from tirdtrack.eval.metrics import score_tracker

    s = score_tracker(runs)
    return s.lt_precision, s.lt_recall, s.lt_f


def fit(args: argparse.Namespace) -> int:
    from tirdtrack.eval.calibration import (
        apply_knots,
        calibration_knots,
        expected_calibration_error,
        reliability_bins,
    )

    runs = _runs(args.dataset, args.results)
    parts = [_labels(r, args.iou) for r in runs]
    scores = np.concatenate([p[0] for p in parts])
    right = np.concatenate([p[1] for p in parts])
    if args.apply:
        knots = tuple(float(v) for v in args.apply.split(","))
        print("applying the given knots (out-of-sample check)")
    else:
        knots = calibration_knots(scores, right, args.knots)
    cal = apply_knots(scores, knots)
    ece_raw = expected_calibration_error(scores, right)
    ece_cal = expected_calibration_error(cal, right)
    raw_lt = _lt(runs)
    cal_runs = [replace(r, confidence=apply_knots(r.confidence, knots)) for r in runs]
    cal_lt = _lt(cal_runs)
    print(f"{len(runs)} sequences, {len(scores)} frames, {right.mean():.3f} of them right")
    where = "given knots" if args.apply else "in-sample"
    print(f"ECE raw {ece_raw:.3f} -> calibrated {ece_cal:.3f} ({where}, 10 bins)")
    print(f"VOT-LT raw        Pr {raw_lt[0]:.3f} Re {raw_lt[1]:.3f} F {raw_lt[2]:.3f}")
    print(f"VOT-LT calibrated Pr {cal_lt[0]:.3f} Re {cal_lt[1]:.3f} F {cal_lt[2]:.3f}")
    flat = ",".join(f"{v:g}" for v in knots)
    print(f"--opt score_calibration={flat}")
    print(f"track:\n  score_calibration: [{', '.join(f'{v:g}' for v in knots)}]")
    if args.png is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(9, 4))
        for ax, probs, title, ece in (
            (axes[0], scores, "raw heat-map peak", ece_raw),
            (axes[1], cal, "calibrated (isotonic on val)", ece_cal),
        ):
            mean_p, frac, count = reliability_bins(probs, right)
            ok = count > 0
            ax.plot([0, 1], [0, 1], "k--", lw=1)
            ax.bar(
                (np.arange(10) + 0.5)[ok] / 10, frac[ok], width=0.09, alpha=0.6, label="observed"
            )
            ax.plot(mean_p[ok], frac[ok], "o-", color="C3", label="mean score")
            ax.set(
                xlim=(0, 1),
                ylim=(0, 1),
                xlabel="reported score",
                ylabel="fraction right (IoU >= 0.5)",
                title=f"{title}: ECE {ece:.3f}",
            )
            ax.legend(loc="upper left")
        fig.tight_layout()
        args.png.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.png.with_suffix(".tmp.png")
        fig.savefig(tmp, dpi=90)
        tmp.replace(args.png)
        print(f"reliability diagram: {args.png}")
    return 0


def _scenario(name: str) -> str:
    m = re.match(r"^[a-z]+_\d+_(.+)$", name)
    return m.group(1) if m else name


def table(args: argparse.Namespace) -> int:
    from tirdtrack.core.boxes import box_iou
    from tirdtrack.eval.metrics import ao_ious, score_tracker
    from tirdtrack.eval.report import tracker_name

    named = [tracker_name(s) for s in args.results]
    all_runs = {n: _runs(args.dataset, p) for n, p in named}
    scen = sorted({_scenario(r.name) for runs in all_runs.values() for r in runs})
    head = ["tracker", *scen, "AO", "SR@0.5", "Pr", "Re", "F", "start IoU", "fps"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, runs in all_runs.items():
        s = score_tracker(runs)
        cells = []
        for sc in scen:
            ious = [ao_ious(r) for r in runs if _scenario(r.name) == sc]
            pooled = np.concatenate(ious) if ious else np.zeros(0)
            cells.append(f"{pooled.mean():.3f}" if len(pooled) else "–")
        start = [
            float(box_iou(r.pred_xywh[r.init_index][None], r.gt_xywh[r.init_index][None])[0])
            for r in runs
        ]
        print(
            "| "
            + " | ".join(
                [
                    name,
                    *cells,
                    f"{s.ao:.3f}",
                    f"{s.sr[0.5]:.3f}",
                    f"{s.lt_precision:.3f}",
                    f"{s.lt_recall:.3f}",
                    f"{s.lt_f:.3f}",
                    f"{np.mean(start):.3f}",
                    f"{s.fps:.1f}",
                ]
            )
            + " |"
        )
    return 0


def speed(args: argparse.Namespace) -> int:
    """Per-frame time of normal and re-detection frames (one thread), and the overall fps."""
    import time

    import torch

    from tirdtrack.io.dataset import open_path
    from tirdtrack.track.registry import TrackerSpec, build_tracker

    torch.set_num_threads(1)
    opts = dict(_option(o) for o in args.opt)
    tracker = build_tracker(TrackerSpec("net", args.model, "cpu", opts))
    lt = getattr(tracker, "_longterm", None)
    normal, redet = [], []
    for seq in open_path(args.dataset)[: args.sequences]:
        wanted = tuple(m for m in (*tracker.modalities, "depth") if seq.has(m))
        tracker.initialize(seq.frame(0, wanted), seq.gt_xywh[0], seq.meta)
        for i in range(1, len(seq)):
            frame = seq.frame(i, wanted)
            before = lt.redetections if lt is not None else 0
            t0 = time.perf_counter()
            tracker.track(frame)
            dt = time.perf_counter() - t0
            (redet if lt is not None and lt.redetections > before else normal).append(dt)
    all_t = np.array(normal + redet)
    print(f"frames {len(all_t)}, re-detection frames {len(redet)}")
    print(f"normal frame median {1e3 * np.median(normal):.1f} ms")
    if redet:
        ratio = np.median(redet) / np.median(normal)
        print(
            f"re-detection frame median {1e3 * np.median(redet):.1f} ms, "
            f"max {1e3 * np.max(redet):.1f} ms: {ratio:.2f}x a normal frame"
        )
    print(f"overall {len(all_t) / all_t.sum():.1f} frames/s (tracker time, 1 thread)")
    return 0


def _option(text: str) -> tuple[str, object]:
    from tirdtrack.cli.options import key_value

    return key_value(text)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit", help="fit the presence calibration on a val run")
    f.add_argument("--dataset", type=Path, required=True)
    f.add_argument("--results", type=Path, required=True)
    f.add_argument("--knots", type=int, default=10)
    f.add_argument("--iou", type=float, default=0.5, help="IoU that makes a frame right")
    f.add_argument("--png", type=Path, help="reliability diagram")
    f.add_argument("--apply", help="score the given knots x0,y0,x1,... instead of fitting")
    t = sub.add_parser("table", help="per-scenario AO, AO / F overall, start IoU")
    t.add_argument("--dataset", type=Path, required=True)
    t.add_argument("results", nargs="+", help="NAME=RESULTS or a results folder")
    sp = sub.add_parser("speed", help="cost of a re-detection frame against a normal one")
    sp.add_argument("--model", type=Path, required=True)
    sp.add_argument("--dataset", type=Path, required=True)
    sp.add_argument("--sequences", type=int, default=2)
    sp.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    return {"fit": fit, "table": table, "speed": speed}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())

"""TIR-D when the LiDAR is missing: full depth, depth dropped for stretches, no depth at all.

Issue 15.5. Every model tracks the same simulated sequences (default: the val suite, which no
model trains on) three times:

- ``full``: the recorded depth;
- ``stretches``: depth frames blanked (no return at all, as a LiDAR dropout or a lost driver
  gives) in alternating stretches of ``--stretch`` frames, starting after the first stretch, so
  the template always sees depth;
- ``none``: thermal-only (no depth loader at all, as a thermal-only dataset).

A model that needs depth (no ``optional_modalities``) is scored only where it can run; a thermal
model (STARK-T) reads no depth, so its three columns are the same run. Prints a Markdown table of
pooled AO (GOT-10k style, absent frames excluded) per model and condition::

    .venv/bin/python -m benchmarks.depth_dropout TIR-D=runs/tird_nano-001/final.pt \\
        STARK-T=src/tirdtrack/assets/stark_t_fast.safetensors --data cache/sim/val
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
CONDITIONS = ("full", "stretches", "none")


def dropout_frames(n: int, stretch: int) -> np.ndarray:
    """``(n,)`` bool, True where depth is blanked: every second stretch, from the second on."""
    idx = np.arange(n)
    return (idx // max(1, int(stretch))) % 2 == 1


def with_depth(seq, condition: str, stretch: int):
    """``seq`` with its depth as ``condition`` says (a new in-memory :class:`Sequence`)."""
    from tirdtrack.core.sequence import Sequence

    loaders = {m: (lambda i, m=m: seq.load(m, i)) for m in seq.modalities if m != "depth"}
    if condition == "full" and seq.has("depth"):
        loaders["depth"] = lambda i: seq.load("depth", i)
    elif condition == "stretches" and seq.has("depth"):
        gone = dropout_frames(len(seq), stretch)

        def depth(i: int) -> np.ndarray:
            d = seq.load("depth", i)
            return np.zeros_like(d) if gone[i] else d

        loaders["depth"] = depth
    return Sequence(seq.meta, seq.gt_xywh, loaders, path=seq.path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", help="NAME=MODEL (.safetensors / .pt)")
    ap.add_argument("--data", type=Path, default=ROOT / "cache" / "sim" / "val")
    ap.add_argument("--sequences", type=int, default=9, help="first N sequences of the suite")
    ap.add_argument("--stretch", type=int, default=25, help="frames per dropout stretch")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    from tirdtrack.eval.metrics import SequenceRun, score_tracker
    from tirdtrack.io.dataset import read_dataset
    from tirdtrack.track.registry import TrackerSpec, build_tracker
    from tirdtrack.track.runner import track_sequence

    seqs = list(read_dataset(args.data))[: args.sequences]
    print(
        f"_{len(seqs)} sequences of {args.data.name}, depth stretches of {args.stretch} frames; "
        f"{os.cpu_count()}-CPU machine, load {os.getloadavg()[0]:.1f}, {args.threads} thread(s)_\n"
    )
    print("| model | " + " | ".join(CONDITIONS) + " |\n|---|" + "---:|" * len(CONDITIONS))
    for item in args.models:
        name, _, path = item.partition("=")
        tracker = build_tracker(TrackerSpec("net", checkpoint=path))
        net = tracker.net  # type: ignore[attr-defined]
        uses_depth = "depth" in net.modalities
        optional = "depth" in getattr(net, "optional_modalities", ())
        cells = []
        cache: dict[str, float] = {}
        for cond in CONDITIONS:
            if not uses_depth and cache:
                cells.append(f"{next(iter(cache.values())):.3f}")
                continue
            if uses_depth and cond != "full" and not optional:
                cells.append("refuses")
                continue
            runs = []
            for seq in seqs:
                view = with_depth(seq, cond, args.stretch)
                runs.append(SequenceRun.of(seq, track_sequence(tracker, view)))
            ao = score_tracker(runs).ao
            cache[cond] = ao
            cells.append(f"{ao:.3f}" if math.isfinite(ao) else "n/a")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

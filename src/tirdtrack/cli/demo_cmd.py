"""``tirdtrack demo``: simulate a hard sequence, track it with the shipped model, score and render.

Nothing is downloaded: the simulator makes the data and the model ships with the package. Output:
``OUT/dataset`` (the simulated sequence), ``OUT/results/<tracker>/`` (result files),
``OUT/report/`` (tables and plots) and ``OUT/<sequence>.mp4`` (TIR | depth, boxes, score, range).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Simulate one sequence of a hard scenario (default: crossing, a second person with the "
            "same heat signature), track it with the shipped TIR-D model and the HotBlob baseline, "
            "print AO / SR / F and write the result files, a report and a video."
        ),
    )
    p.add_argument("--out", type=Path, default=Path("runs/demo"), help="output folder (recreated)")
    p.add_argument("--scenario", default="crossing", help="simulator scenario (simulate --list)")
    p.add_argument("--seed", type=int, default=20261213, help="simulator seed")
    p.add_argument("--frames", type=int, default=150, help="frames at 25 fps (default 150)")
    p.add_argument(
        "--model",
        type=Path,
        default=None,
        help="checkpoint (.pt) or exported .safetensors (default: the shipped model)",
    )
    p.add_argument("--gif", action="store_true", help="write a GIF instead of an MP4")
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.demo import run_demo

    if args.frames < 2:
        raise ValueError(f"--frames must be at least 2, got {args.frames}")
    res = run_demo(
        args.out,
        scenario=args.scenario,
        seed=args.seed,
        n_frames=args.frames,
        model=args.model,
        video_suffix=".gif" if args.gif else ".mp4",
    )
    print(f"sequence  {res.sequence}")
    print(res.table_markdown)
    print(f"report    {res.report_dir}/report.md")
    print(f"video     {res.video}")
    print("seconds   " + ", ".join(f"{k} {v:.1f}" for k, v in res.seconds.items()))
    return 0

"""``tirdtrack simulate``: synthetic TIR + VLP-16 sequences with exact ground truth.

One sequence: ``--scenario NAME --seed N --frames N --out DIR [--rgb [LIGHTING]] [--raw]``.
A dataset: ``--suite train|val|test --seed N --out DIR [--sequences N] [--frames N]``.
``--list`` prints the scenarios, one line each.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Simulate a thermal camera (256x192, 25 fps) and a Velodyne VLP-16 on a robot, a mast, "
            "a drone or in the hand, indoors or outdoors, in clear air, fog, rain or smoke, with "
            "walking, sitting and bending people, and write the sequence in the project format "
            "(raw 16-bit thermal, projected LiDAR depth, dense true depth, tight boxes from the "
            "object-id buffer). The same command twice gives byte-identical files."
        ),
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--scenario", metavar="NAME", help="one sequence of this scenario")
    what.add_argument("--suite", choices=("train", "val", "test"), help="a dataset (list.txt)")
    what.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--seed", type=int, default=0, help="scene / people / noise seed (default 0)")
    p.add_argument(
        "--frames",
        type=int,
        default=250,
        metavar="N",
        help="frames per sequence (default 250 = 10 s)",
    )
    p.add_argument(
        "--sequences",
        type=int,
        default=18,
        metavar="N",
        help="sequences in a suite (default 18; every scenario appears before any repeats)",
    )
    p.add_argument("--out", type=Path, metavar="DIR", help="output sequence or dataset folder")
    p.add_argument(
        "--rgb",
        nargs="?",
        const="lit",
        default=None,
        choices=("lit", "dim", "dark", "backlit"),
        help="also render visible images under this lighting (default lit)",
    )
    p.add_argument(
        "--tir",
        choices=("raw", "agc"),
        default="raw",
        help="tir/ frames: raw = 16-bit radiometric counts (centikelvin; default), agc = the "
        "camera's 8-bit AGC video (like real cores and public thermal benchmarks)",
    )
    p.add_argument(
        "--raw",
        action="store_true",
        help="also write the raw streams to DIR/raw as a log folder 'tirdtrack convert' reads: "
        "thermal/<t_ns>.png (16-bit; thermal_agc/ 8-bit), lidar/<stamp_ns>.npy full sweeps "
        "(x,y,z,intensity,ring,time,t_ns,label), calibration.yaml",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes rendering the frames (default: the CPUs this process may use, at most "
        "4); the files are byte-identical for any N",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.sim.scenarios import SCENARIOS

    if args.list:
        width = max(len(n) for n in SCENARIOS)
        for n, s in SCENARIOS.items():
            sys.stdout.write(f"{n:<{width}}  {s.description}\n")
        return 0
    if args.out is None:
        raise ValueError("simulate: --out DIR is required")
    from tirdtrack.sim.parallel import available_workers
    from tirdtrack.sim.writer import simulate_sequence, simulate_suite

    workers = available_workers() if args.workers is None else args.workers
    if workers < 1:
        raise ValueError(f"simulate: --workers must be >= 1, got {workers}")

    # What every sequence is written with, one sequence or a suite.
    options = {"rgb": args.rgb, "raw": args.raw, "tir": args.tir, "workers": workers}
    if args.suite:
        paths = simulate_suite(
            args.out, args.suite, args.seed, args.sequences, args.frames, **options
        )
        sys.stdout.write(f"wrote {len(paths)} sequences and {args.out / 'list.txt'}\n")
        return 0
    if args.scenario not in SCENARIOS:
        raise ValueError(
            f"simulate: unknown scenario {args.scenario!r}; expected one of {', '.join(SCENARIOS)}"
        )
    path = simulate_sequence(args.out, args.scenario, args.seed, args.frames, **options)
    sys.stdout.write(f"wrote {path}\n")
    return 0

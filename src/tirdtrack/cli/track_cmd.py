"""``tirdtrack track --model CKPT --dataset DIR --out RESULTS [--workers N] [--tracker NAME]``.

Runs a tracker (the learned ``net`` from a checkpoint, or a baseline: ``hotblob``,
``nanotrack`` (OpenCV's TrackerNano), ``mil`` (OpenCV's MIL), ``identity``) over every
sequence of a dataset and writes result files; finished sequences are skipped on rerun.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .options import key_value


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Track every sequence of a dataset from its frame-0 box and write <seq>.txt, "
            "<seq>_confidence.value, <seq>_time.txt and <seq>_range.txt into the results folder. "
            "Sequences with complete results are skipped, so an interrupted run resumes."
        ),
    )
    p.add_argument("--model", type=Path, metavar="CKPT", help="checkpoint for --tracker net")
    p.add_argument(
        "--tracker",
        default=None,
        help=(
            "net (needs --model), nanotrack, mil, hotblob or identity "
            "(default: net with --model, else error)"
        ),
    )
    p.add_argument(
        "--dataset",
        type=Path,
        required=True,
        help="dataset folder (with list.txt) or a single sequence folder",
    )
    p.add_argument("--out", type=Path, required=True, metavar="RESULTS", help="results folder")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument(
        "--device", default="cpu", help="torch device for net, e.g. cuda:0 (default cpu)"
    )
    p.add_argument(
        "--opt",
        type=key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="tracker option, e.g. --opt update_interval=25 --opt threshold=otsu (a comma "
        "list of numbers is a list: --opt score_calibration=0,0,0.4,0.9,1,1); repeatable",
    )
    p.add_argument(
        "--config",
        type=Path,
        metavar="EXP.yaml",
        help="experiment config whose track: section sets the net tracker (update interval, "
        "thresholds, search widening); default: the checkpoint's own, else TrackConfig defaults",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a --config value, e.g. --set track.widen_factor=1.3; repeatable",
    )
    p.add_argument(
        "--init",
        choices=("nearest", "center", "largest"),
        default=None,
        help="start without the ground-truth box: on the thermal person proposal nearest in "
        "depth (tallest without depth), nearest the image centre, or largest; the choice is "
        "printed per sequence (default: the first ground-truth box)",
    )
    p.add_argument("--overwrite", action="store_true", help="track finished sequences again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.io.dataset import open_path
    from tirdtrack.track.registry import TRACKERS, TrackerSpec
    from tirdtrack.track.runner import run_dataset

    name = args.tracker or ("net" if args.model is not None else None)
    if name is None:
        raise ValueError(f"give --model CKPT or --tracker (one of {', '.join(sorted(TRACKERS))})")
    if name not in TRACKERS:
        raise ValueError(f"unknown tracker {name!r}; expected one of {', '.join(sorted(TRACKERS))}")
    if name == "net" and args.model is None:
        raise ValueError("--tracker net needs --model CKPT")
    if args.model is not None and not args.model.is_file():
        raise FileNotFoundError(f"{args.model}: checkpoint not found")
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    options: dict[str, object] = dict(args.opt)
    if args.config is not None:
        if name != "net":
            raise ValueError(f"--config sets the net tracker; --tracker {name} takes --opt")
        from tirdtrack.config import load_config, resolve_track_config
        from tirdtrack.track.registry import track_options

        # the config's track section (whole) over the model's carried settings, --opt over it
        track = load_config(args.config, args.overrides).track
        options = track_options(resolve_track_config(track, options, where="--opt"))
    elif args.overrides:
        raise ValueError("--set needs --config EXP.yaml")
    spec = TrackerSpec(name, args.model, args.device, options)
    sequences = open_path(args.dataset)
    summary = run_dataset(
        spec,
        sequences,
        args.out,
        args.workers,
        args.overwrite,
        progress=not args.no_progress,
        init=args.init,
    )
    for seq_name, (frame, box, depth) in sorted(summary.starts.items()):
        where = f" at {depth:.2f} m" if depth == depth else ""
        print(
            f"{seq_name}: --init {args.init} chose the person at "
            f"[{', '.join(f'{v:.1f}' for v in box)}]{where} in frame {frame}"
        )
    print(
        f"{name}: tracked {len(summary.tracked)} sequences ({summary.frames} frames, "
        f"{summary.fps:.1f} fps in the tracker), skipped {len(summary.skipped)} finished; "
        f"results in {args.out}"
    )
    return 0

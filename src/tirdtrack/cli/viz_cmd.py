"""``tirdtrack viz --seq SEQ --results FILE [--results FILE ...] --out video.mp4|gif``.

Draws thermal and depth side by side with the ground truth and each tracker's box, score and
range. ``FILE`` is a ``<seq>.txt`` box file (its ``_confidence.value`` / ``_range.txt`` companions
are read too) or a results folder holding one; ``NAME=FILE`` names the tracker in the legend
(default: the results folder's name).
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
            "Render a sequence with tracking results: thermal | depth (fixed metric colours), "
            "ground-truth box in green, one colour per tracker, score and range per frame."
        ),
    )
    p.add_argument("--seq", type=Path, required=True, help="sequence folder (any layout)")
    p.add_argument(
        "--results",
        action="append",
        required=True,
        metavar="FILE",
        help="<seq>.txt result file or a results folder, optionally NAME=FILE; repeatable",
    )
    p.add_argument("--out", type=Path, required=True, help="output video, .mp4 or .gif")
    p.add_argument("--scale", type=int, default=2, help="pixel upscaling (default 2)")
    p.add_argument("--fps", type=float, default=None, help="frame rate (default: the sequence's)")
    p.add_argument(
        "--depth-range",
        type=float,
        nargs=2,
        default=(0.0, 10.0),
        metavar=("MIN_M", "MAX_M"),
        help="metric range of the depth colours (default 0 10)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.eval.video import VideoTrack, write_video
    from tirdtrack.io.dataset import open_sequence
    from tirdtrack.io.results import read_results

    if args.out.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"{args.out}: output must end in .mp4 or .gif")
    if args.scale < 1:
        raise ValueError(f"--scale must be >= 1, got {args.scale}")
    seq = open_sequence(args.seq)
    tracks = []
    for spec in args.results:
        name, path = "", Path(spec)
        if "=" in spec and not path.exists():
            name, rest = spec.split("=", 1)
            path = Path(rest)
        if path.is_dir():
            path = path / f"{seq.name}.txt"
        if not path.is_file():
            raise FileNotFoundError(f"{path}: result file not found")
        stem = path.name[: -len(".txt")] if path.name.endswith(".txt") else path.stem
        result = read_results(path.parent, stem, n_frames=len(seq))
        tracks.append(VideoTrack(name or path.parent.resolve().name, result))
    out = write_video(args.out, seq, tracks, args.scale, args.fps, tuple(args.depth_range))
    print(f"wrote {out} ({len(seq)} frames, {len(tracks)} tracker(s))")
    return 0

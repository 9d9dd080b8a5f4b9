"""``tirdtrack inspect PATH``: validate a sequence or dataset folder and summarise it.

Works on the project's sequence folders, dataset folders (``list.txt``) and the foreign layouts
:func:`tirdtrack.io.dataset.open_sequence` recognises. Exit code 2 with the reader's message (file,
line or frame, fault) when anything is inconsistent.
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
            "Validate a sequence folder (tirdtrack, GOT-10k, LSOTB-TIR/PTB-TIR, RGBT234 or "
            "DepthTrack layout) or a dataset folder with list.txt, and print a summary: frames, "
            "size, fps, modalities, absent frames, depth fill ratio, box size range, tags."
        ),
    )
    p.add_argument("path", type=Path, help="sequence folder or dataset folder (with list.txt)")
    p.add_argument(
        "--preview",
        type=Path,
        metavar="OUT.png",
        help="write a contact sheet (TIR | depth on a fixed metric scale | box overlay); for a "
        "dataset, one sheet per sequence named OUT_<sequence>.png",
    )
    p.add_argument(
        "--frames",
        type=int,
        default=4,
        metavar="N",
        help="evenly spaced frames sampled for the preview rows and the depth fill ratio "
        "(default 4)",
    )
    p.add_argument(
        "--depth-range",
        type=float,
        nargs=2,
        default=(0.0, 10.0),
        metavar=("MIN_M", "MAX_M"),
        help="metric range of the preview's depth colormap (default 0 10)",
    )
    p.add_argument(
        "--all-frames",
        action="store_true",
        help="decode and check every frame of every modality (slow), not only the first",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.io.dataset import format_summary, open_path, summarize_sequence
    from tirdtrack.io.preview import write_preview

    if args.frames < 1:
        raise ValueError(f"--frames must be at least 1, got {args.frames}")
    lo, hi = args.depth_range
    if not hi > lo:
        raise ValueError(f"--depth-range: MAX_M must exceed MIN_M, got {lo} {hi}")
    if not args.path.exists():
        raise FileNotFoundError(f"{args.path}: no such file or folder")
    sequences = open_path(args.path, check_all_frames=args.all_frames)
    total, absent = 0, 0
    for seq in sequences:
        summary = summarize_sequence(seq, args.frames)
        total += summary.n_frames
        absent += summary.n_absent
        print(format_summary(summary))
        if seq.meta.extra.get("groundtruth") == "first_frame_only":
            print("  note        ground truth given for the first frame only (a test split)")
        if args.preview:
            out = args.preview
            if len(sequences) > 1:
                # One sheet per sequence, named after it, beside the requested path.
                out = out.with_name(f"{out.stem}_{seq.name}{out.suffix or '.png'}")
            write_preview(seq, out, args.frames, (lo, hi))
            print(f"  preview     {out}")
    if len(sequences) > 1:
        print(f"dataset {args.path}: {len(sequences)} sequences, {total} frames, {absent} absent")
    print("OK")
    return 0

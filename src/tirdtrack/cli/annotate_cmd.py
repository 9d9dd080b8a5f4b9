"""``tirdtrack annotate DATASET [--port N] [--host ADDR] [--model M | --tracker NAME]``.

Serves the tracker-assisted annotation page for a dataset folder (``list.txt``) or one sequence
folder, prints its address, and saves ``groundtruth.txt`` + ``keyframes.json`` into each sequence
folder as the user works (docs/annotate.md). Ctrl+C (or SIGTERM) saves and stops.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path

log = logging.getLogger(__name__)


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    from .options import key_value

    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Annotate the target's box in a browser: draw it on a few keyframes, the tracker fills "
            "in the frames between them (forward and backward), correct where it drifts. Saves "
            "groundtruth.txt and keyframes.json in each sequence folder (autosave, journal of "
            "edits: nothing acknowledged is lost on a crash)."
        ),
    )
    p.add_argument("dataset", type=Path, help="dataset folder (list.txt) or one sequence folder")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0 = any free)")
    p.add_argument(
        "--model",
        type=Path,
        default=None,
        help="tracker model (.safetensors or .pt; default: the shipped tird_fast)",
    )
    p.add_argument(
        "--tracker",
        default=None,
        help="net (default, with --model or the shipped model), hotblob or identity",
    )
    p.add_argument(
        "--fallback-model",
        type=Path,
        default=None,
        help="model for sequences lacking a modality the tracker reads, e.g. thermal-only "
        "sequences for a TIR-D model (default: the shipped stark_t_fast)",
    )
    p.add_argument("--device", default="cpu", help="torch device, e.g. cuda:0 (default cpu)")
    p.add_argument(
        "--opt",
        type=key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="tracker option (as for tirdtrack track); repeatable",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch threads for the tracker (default: all cores but one, at least 1)",
    )
    p.add_argument(
        "--agree-iou",
        type=float,
        default=0.5,
        help="forward/backward boxes overlapping this much are blended, else the nearer "
        "keyframe's is taken and the frame flagged (default 0.5)",
    )
    p.add_argument(
        "--low-score",
        type=float,
        default=0.2,
        help="tracker score below which a frame is flagged low-confidence (default 0.2)",
    )
    p.add_argument(
        "--depth-range",
        type=float,
        nargs=2,
        default=(0.0, 10.0),
        metavar=("MIN_M", "MAX_M"),
        help="depth display colour range in metres (default 0 10)",
    )
    return p


def _specs(args: argparse.Namespace) -> tuple[object, object]:
    from tirdtrack.demo import shipped_model
    from tirdtrack.track.registry import TRACKERS, TrackerSpec

    name = args.tracker or "net"
    if name not in TRACKERS:
        raise ValueError(f"unknown tracker {name!r}; expected one of {', '.join(sorted(TRACKERS))}")
    options = dict(args.opt)
    if name != "net":
        if args.model is not None:
            raise ValueError(f"--model is for --tracker net, not {name}")
        return TrackerSpec(name, None, args.device, options), None
    model = args.model if args.model is not None else shipped_model("tird_fast")
    if model is None:
        raise FileNotFoundError("no --model given and no shipped tird_fast model found")
    if not Path(model).is_file():
        raise FileNotFoundError(f"{model}: model not found")
    fallback = (
        args.fallback_model if args.fallback_model is not None else shipped_model("stark_t_fast")
    )
    if fallback is not None and not Path(fallback).is_file():
        raise FileNotFoundError(f"{fallback}: fallback model not found")
    primary = TrackerSpec("net", model, args.device, options)
    # the fallback takes the same tracker settings only where they are generic (device); the
    # model's own exported settings are its defaults
    second = TrackerSpec("net", fallback, args.device, {}) if fallback is not None else None
    return primary, second


def run(args: argparse.Namespace) -> int:
    import torch

    from tirdtrack.annotate.app import open_annotator
    from tirdtrack.annotate.render import DisplayConfig
    from tirdtrack.annotate.server import is_loopback, make_server
    from tirdtrack.annotate.session import SessionConfig
    from tirdtrack.annotate.state import MergeConfig

    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port must be in 0..65535, got {args.port}")
    threads = args.threads if args.threads is not None else max(1, (os.cpu_count() or 2) - 1)
    if threads < 1:
        raise ValueError(f"--threads must be >= 1, got {threads}")
    # one core stays free for the server and the page while the tracker runs
    torch.set_num_threads(threads)
    primary, fallback = _specs(args)
    cfg = SessionConfig(merge=MergeConfig(args.agree_iou, args.low_score))
    display = DisplayConfig(depth_min_m=args.depth_range[0], depth_max_m=args.depth_range[1])
    annot = open_annotator(args.dataset, primary, fallback, cfg, display)  # type: ignore[arg-type]
    try:
        server = make_server(annot.session, annot.renderers, args.host, args.port)
    except OSError as exc:
        annot.session.close()
        raise ValueError(
            f"cannot serve on {args.host}:{args.port}: {exc.strerror or exc}"
        ) from None
    if not is_loopback(args.host):
        print(
            f"tirdtrack annotate: warning: serving on {args.host}, reachable from other machines; "
            "anyone who can reach it can read the frames and edit the annotation",
            file=sys.stderr,
        )

    def _stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, _stop)
    annot.session.start()
    n = annot.session.n_sequences
    print(
        f"tirdtrack annotate: {n} sequence{'s' if n != 1 else ''} at {server.url}  "
        "(Ctrl+C saves and stops)",
        flush=True,
    )
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        server.server_close()
        annot.session.close()
    print("tirdtrack annotate: saved, stopped", flush=True)
    return 0

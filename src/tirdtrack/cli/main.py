"""``tirdtrack <command>``: the single console entry point.

Each subcommand lives in its own module ``tirdtrack.cli.<name>`` exposing
``add_parser(subparsers) -> argparse.ArgumentParser`` and ``run(args) -> int``. Modules are listed
explicitly (no import-time registry magic) and imported lazily, so ``tirdtrack --help`` stays fast
and a command's heavy dependencies (torch, rosbags) load only when that command runs.

Exit codes: 0 success, 1 the job failed (e.g. metrics below a requested bar), 2 bad usage or bad
input (a file that is missing, truncated or inconsistent; the message names it), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from tirdtrack import __version__
from tirdtrack.core.errors import one_line

#: (command, module, one-line help). Add a line here when a command lands.
COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("inspect", "tirdtrack.cli.inspect_cmd", "validate a sequence or dataset and summarise it"),
    (
        "eval",
        "tirdtrack.cli.eval_cmd",
        "score result folders: tables, plots, per-scenario breakdown",
    ),
    ("track", "tirdtrack.cli.track_cmd", "run a tracker over a dataset and write result files"),
    ("viz", "tirdtrack.cli.viz_cmd", "render a sequence with tracking results to mp4 or gif"),
    ("simulate", "tirdtrack.cli.simulate_cmd", "synthetic TIR + VLP-16 sequences with exact truth"),
    ("convert", "tirdtrack.cli.convert_cmd", "robot log (bag / folder) + calibration → sequence"),
    ("depth", "tirdtrack.cli.depth_cmd", "one point cloud + calibration → metric depth PNG"),
    ("train", "tirdtrack.cli.train_cmd", "train one stage (config + --init/--resume) into runs/"),
    ("demo", "tirdtrack.cli.demo_cmd", "simulate a hard sequence, track it with the shipped model"),
    (
        "model",
        "tirdtrack.cli.model_cmd",
        "model info, official STARK import, safetensors / ONNX export",
    ),
    (
        "follow",
        "tirdtrack.cli.follow_cmd",
        "track a bag / MCAP / sequence / video live; MCAP, Foxglove, ROS 2 outputs",
    ),
    ("annotate", "tirdtrack.cli.annotate_cmd", "label sequences in the browser, tracker-assisted"),
    ("finetune", "tirdtrack.cli.finetune_cmd", "fine-tune on annotated sequences, held-out AO"),
)

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class InputError(Exception):
    """Bad user input (file missing, malformed, inconsistent); the message names file and fault."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tirdtrack",
        description="Thermal + LiDAR-depth person tracking: simulate, convert, train, track.",
    )
    parser.add_argument("--version", action="version", version=f"tirdtrack {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more logging (-vv: debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module, help_text in COMMANDS:
        mod = importlib.import_module(module)
        p = mod.add_parser(sub, name, help_text)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "_run", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args._run(args) or 0)
    except (InputError, FileNotFoundError, ValueError) as exc:
        print(f"tirdtrack {args.command}: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        # A folder where a file was expected, a symlink loop, no permission, a full disk: the
        # OS names the path; no traceback for what is the user's file system, not our bug.
        where = f"{exc.filename}: " if exc.filename else ""
        fault = exc.strerror or str(exc)
        print(f"tirdtrack {args.command}: error: {where}{one_line(fault)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"tirdtrack {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``tirdtrack train CONFIG [--set k=v ...] [--init KIND:PATH] [--resume RUN_DIR] [--out DIR]``.

Loads the experiment config (``_base_`` chain + overrides), then calls
:func:`tirdtrack.train.train`. Under ``torchrun --nproc-per-node N tirdtrack train ...`` every
process runs this command and they train one model with DDP.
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
            "Train one stage of an experiment (configs/train/*.yaml) into an auto-numbered run "
            "directory holding the resolved config, logs, TensorBoard scalars and checkpoints. "
            "Two-phase recipe: train configs/train/stark_t_fast.yaml, then "
            "configs/train/tird_fast.yaml --init thermal:<phase-1 run>/final.pt."
        ),
    )
    p.add_argument(
        "config",
        type=Path,
        nargs="?",
        help="experiment YAML (optional with --resume: the run's own config.yaml is used)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config value, e.g. --set train.lr=2e-4 (repeatable)",
    )
    p.add_argument(
        "--init",
        metavar="KIND:PATH",
        help="initial weights: thermal:CKPT (phase-1 model into every stream; alias phase1:), "
        "stark:CKPT (official STARK), imagenet:FILE (torchvision), ckpt:CKPT (same "
        "architecture: a .pt checkpoint or an exported .safetensors model)",
    )
    p.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue a run directory")
    p.add_argument(
        "--out", type=Path, default=Path("runs"), help="root of new run directories (runs)"
    )
    p.add_argument(
        "--until-epoch",
        type=int,
        metavar="E",
        help="stop after epoch E (resume later with --resume); the schedule still spans all epochs",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.config import load_config
    from tirdtrack.train import train

    if args.config is None and args.resume is None:
        raise ValueError("give a CONFIG file, or --resume RUN_DIR")
    if args.resume is not None and args.init is not None:
        raise ValueError("--init and --resume exclude each other (a resumed run has its weights)")
    cfg = None
    if args.config is not None:
        cfg = load_config(args.config, args.overrides)
    elif args.overrides:
        cfg = load_config(args.resume / "config.yaml", args.overrides)
    result = train(
        cfg, out=args.out, init=args.init, resume=args.resume, until_epoch=args.until_epoch
    )
    done = result.final_checkpoint or result.run_dir
    print(f"{result.run_dir}: {result.epochs_done} epochs; weights: {done}")
    return 0

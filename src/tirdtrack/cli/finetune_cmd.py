"""``tirdtrack finetune DATASET --out DIR [--model M] [--holdout F] [--epochs E] [--set k=v]``.

Fine-tunes a model (default: the shipped ``tird_fast``, or ``stark_t_fast`` for thermal-only
data) on annotated sequences and prints AO / SR@0.5 on a held-out part before and after
(docs/annotate.md). A rerun with the same arguments resumes.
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
            "Hold out the last part of every annotated sequence (or the last sequences), score "
            "the model there, train it further on the rest, score it again, and export the "
            "result as DIR/<model>_finetuned.safetensors. Short enough for a CPU with the "
            "defaults."
        ),
    )
    p.add_argument("dataset", type=Path, help="dataset folder (list.txt) or one sequence folder")
    p.add_argument("--out", type=Path, required=True, help="output folder (data, runs, reports)")
    p.add_argument(
        "--model",
        type=Path,
        default=None,
        help="starting model (.safetensors or .pt); default: the shipped tird_fast when the "
        "sequences have depth, else stark_t_fast",
    )
    p.add_argument(
        "--split",
        choices=("frames", "sequences"),
        default="frames",
        help="hold out the last frames of every sequence (default) or the last sequences",
    )
    p.add_argument("--holdout", type=float, default=0.3, help="held-out fraction (default 0.3)")
    p.add_argument(
        "--gap", type=int, default=0, help="frames left out between the two parts (default 0)"
    )
    p.add_argument("--epochs", type=int, default=4, help="training epochs (default 4)")
    p.add_argument(
        "--samples", type=int, default=512, help="training pairs per epoch (default 512)"
    )
    p.add_argument("--lr", type=float, default=1e-4, help="base learning rate (default 1e-4)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--threads", type=int, default=0, help="torch threads (default: torch's)")
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override the experiment config, e.g. --set train.batch_size=8; repeatable",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def _default_model(dataset: Path) -> Path:
    from tirdtrack.demo import shipped_model
    from tirdtrack.io.dataset import open_path

    has_depth = all(s.has("depth") for s in open_path(dataset))
    model = shipped_model("tird_fast" if has_depth else "stark_t_fast")
    if model is None:
        raise FileNotFoundError("no --model given and no shipped model found")
    return model


def run(args: argparse.Namespace) -> int:
    from tirdtrack.annotate.finetune import FinetuneConfig, run_finetune

    cfg = FinetuneConfig(
        split=args.split,
        holdout_frac=args.holdout,
        gap_frames=args.gap,
        epochs=args.epochs,
        samples_per_epoch=args.samples,
        lr=args.lr,
        seed=args.seed,
        num_threads=args.threads,
        device=args.device,
    )
    model = args.model if args.model is not None else _default_model(args.dataset)
    res = run_finetune(
        args.dataset, model, args.out, cfg, args.overrides, progress=not args.no_progress
    )
    print(f"held-out part: {res.before.frames} annotated frames")
    print(f"before  AO {res.before.ao:.3f}  SR@0.5 {res.before.sr50:.3f}  ({Path(model).name})")
    print(f"after   AO {res.after.ao:.3f}  SR@0.5 {res.after.sr50:.3f}  ({res.model.name})")
    print(f"report  {res.report}")
    return 0

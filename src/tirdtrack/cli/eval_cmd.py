"""``tirdtrack eval RESULTS... --dataset DIR --out REPORT``: score trackers and write a report.

Each ``RESULTS`` is a results folder written by ``tirdtrack track`` (or any tracker using the same
layout), optionally named ``NAME=FOLDER``. The report folder gets ``report.md``, ``table.csv``,
``table.tex``, ``scenarios.csv``, ``scores.json`` and the success / precision plots.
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
            "Score one or more trackers' result folders against a dataset: AO and SR@0.5/0.75/0.85 "
            "(GOT-10k rules), success AUC and precision@20px (OTB), normalised precision (LaSOT), "
            "Pr/Re/F over the confidence sweep (VOT long-term) and fps; tables as Markdown, CSV "
            "and LaTeX, success and precision plots, and a breakdown per scenario tag."
        ),
    )
    p.add_argument(
        "results",
        nargs="+",
        metavar="RESULTS",
        help="results folder of one tracker, or NAME=FOLDER to set the name in the tables",
    )
    p.add_argument(
        "--dataset",
        type=Path,
        required=True,
        help="dataset folder (with list.txt) or a single sequence folder",
    )
    p.add_argument("--out", type=Path, required=True, help="report folder (created)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a protocol rule, e.g. --set curve_absent=exclude --set lt_first_frame="
        "as_result (see docs/evaluation.md); repeatable",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.eval.protocol import DEFAULT_PROTOCOL, protocol_with_overrides
    from tirdtrack.eval.report import evaluate_results, tracker_name, write_report
    from tirdtrack.io.dataset import open_path

    protocol = protocol_with_overrides(DEFAULT_PROTOCOL, args.overrides)
    results: dict[str, Path] = {}
    for spec in args.results:
        name, path = tracker_name(spec)
        if not path.is_dir():
            raise FileNotFoundError(f"{path}: results folder not found")
        if name in results:
            raise ValueError(f"{spec}: tracker name {name!r} given twice; use NAME=FOLDER")
        results[name] = path
    sequences = open_path(args.dataset)
    report = evaluate_results(results, sequences, protocol, dataset=args.dataset.name)
    paths = write_report(report, args.out)
    print(paths["markdown"].read_text(encoding="utf-8").split("## Further scores")[0].rstrip())
    print(f"\nreport written to {args.out}")
    return 0

"""Reports: a Table-I-like table (Markdown, CSV, LaTeX), success and precision plots, and a
per-scenario breakdown from the sequences' tags.

``evaluate_results`` reads result folders (one per tracker, :mod:`tirdtrack.io.results` layout)
against a list of ground-truth sequences; ``write_report`` writes every artefact into one folder.
The protocol's conventions are printed at the top of ``report.md`` so the numbers always travel
with their rules.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tirdtrack.core.atomic import atomic_write, atomic_write_text
from tirdtrack.core.sequence import Sequence as TrackSequence
from tirdtrack.io import DatasetError
from tirdtrack.io.results import read_results, result_paths

from .metrics import SequenceRun, TrackerScores, score_tracker
from .protocol import DEFAULT_PROTOCOL, Protocol

__all__ = [
    "MAIN_COLUMNS",
    "Report",
    "evaluate_results",
    "load_runs",
    "main_table",
    "render_latex",
    "render_markdown",
    "tracker_name",
    "write_report",
]

log = logging.getLogger(__name__)

#: The paper's Table I columns (plus precision and fps), in order.
MAIN_COLUMNS = ("Tracker", "AO", "SR@0.5", "SR@0.85", "Pr", "Re", "F", "Prec@20px", "fps")
#: Further scores, in a second table.
EXTRA_COLUMNS = ("Tracker", "SR@0.75", "AO (seq. mean)", "Success AUC", "Norm. prec@0.2", "Frames")


@dataclass
class Report:
    """Scores of several trackers over one dataset, overall and per scenario tag."""

    protocol: Protocol
    dataset: str
    trackers: dict[str, TrackerScores]
    by_tag: dict[str, dict[str, TrackerScores]] = field(default_factory=dict)
    tag_counts: dict[str, int] = field(default_factory=dict)


def tracker_name(spec: str | Path) -> tuple[str, Path]:
    """``NAME=PATH`` or a plain path (the folder's name becomes the tracker's name)."""
    s = str(spec)
    if "=" in s and not Path(s).exists():
        name, path = s.split("=", 1)
        return name, Path(path)
    p = Path(s)
    return p.resolve().name, p


def load_runs(results_dir: str | Path, sequences: Sequence[TrackSequence]) -> list[SequenceRun]:
    """Pair each sequence's ground truth with the tracker's results in ``results_dir``.

    Raises:
        DatasetError: a sequence has no result file, or a file is malformed (file and line named).
    """
    runs = []
    for seq in sequences:
        if not result_paths(results_dir, seq.name)["boxes"].is_file():
            raise DatasetError(
                f"{result_paths(results_dir, seq.name)['boxes']}: no results for sequence "
                f"{seq.name!r} (run `tirdtrack track` on the whole dataset first)"
            )
        res = read_results(results_dir, seq.name, n_frames=len(seq))
        runs.append(SequenceRun.of(seq, res))
    return runs


def evaluate_results(
    results: Mapping[str, str | Path],
    sequences: Sequence[TrackSequence],
    protocol: Protocol = DEFAULT_PROTOCOL,
    dataset: str = "",
) -> Report:
    """Score every tracker (name → results folder) on ``sequences``, overall and per tag."""
    if not sequences:
        raise ValueError("evaluate: the dataset has no sequences")
    all_runs = {name: load_runs(path, sequences) for name, path in results.items()}
    report = Report(protocol, dataset, {n: score_tracker(r, protocol) for n, r in all_runs.items()})
    tags = sorted({t for s in sequences for t in s.meta.tags})
    for tag in tags:
        # a sequence carries several tags, so the subsets overlap; each is scored on its own
        report.tag_counts[tag] = sum(tag in s.meta.tags for s in sequences)
        report.by_tag[tag] = {
            n: score_tracker([r for r in runs if tag in r.tags], protocol)
            for n, runs in all_runs.items()
        }
    return report


def _f3(v: float) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:.3f}"


def _fps(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:.1f}"


def main_table(report: Report) -> list[list[str]]:
    """Rows of :data:`MAIN_COLUMNS` (strings, 3 decimals), one per tracker, in input order."""
    rows = []
    for name, s in report.trackers.items():
        rows.append(
            [
                name,
                _f3(s.ao),
                _f3(s.sr.get(0.5, math.nan)),
                _f3(s.sr.get(0.85, math.nan)),
                _f3(s.lt_precision),
                _f3(s.lt_recall),
                _f3(s.lt_f),
                _f3(s.precision),
                _fps(s.fps),
            ]
        )
    return rows


def _extra_table(report: Report) -> list[list[str]]:
    return [
        [
            name,
            _f3(s.sr.get(0.75, math.nan)),
            _f3(s.ao_seq_mean),
            _f3(s.auc),
            _f3(s.norm_precision),
            str(s.n_frames),
        ]
        for name, s in report.trackers.items()
    ]


def _tag_table(report: Report) -> tuple[list[str], list[list[str]]]:
    head = ["Scenario", "Sequences", "Tracker", "AO", "SR@0.5", "Success AUC", "Prec@20px", "F"]
    rows = []
    for tag, per in report.by_tag.items():
        for name, s in per.items():
            rows.append(
                [
                    tag,
                    str(report.tag_counts[tag]),
                    name,
                    _f3(s.ao),
                    _f3(s.sr.get(0.5, math.nan)),
                    _f3(s.auc),
                    _f3(s.precision),
                    _f3(s.lt_f),
                ]
            )
    return head, rows


def _md(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def render_markdown(report: Report) -> str:
    """The whole report as Markdown: conventions, main table, further scores, per scenario."""
    n_seq = next(iter(report.trackers.values())).n_sequences if report.trackers else 0
    parts = [
        f"# Tracking report{': ' + report.dataset if report.dataset else ''}",
        "",
        f"{n_seq} sequences. Conventions (tirdtrack.eval.Protocol):",
        "",
        *[f"- {line}" for line in report.protocol.describe()],
        "",
        "## Main table",
        "",
        _md(MAIN_COLUMNS, main_table(report)),
        "",
        "## Further scores",
        "",
        _md(EXTRA_COLUMNS, _extra_table(report)),
        "",
    ]
    if report.by_tag:
        head, rows = _tag_table(report)
        parts += ["## Per scenario tag", "", _md(head, rows), ""]
    return "\n".join(parts)


def _tex_escape(s: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&")):
        s = s.replace(a, b)
    return s.replace("#", r"\#").replace("–", "--")


def render_latex(report: Report) -> str:
    """The main table as a LaTeX ``tabular`` (booktabs), best value per column in bold."""
    rows = main_table(report)
    cols = list(MAIN_COLUMNS)
    # bold the best tracker in each score column (all are higher-is-better)
    for j in range(1, len(cols)):
        vals = [float(r[j]) if r[j] != "–" else -math.inf for r in rows]
        if len(rows) > 1 and max(vals) > -math.inf:
            best = max(vals)
            for r, v in zip(rows, vals, strict=True):
                if v == best:
                    r[j] = rf"\textbf{{{r[j]}}}"
    head = " & ".join(_tex_escape(c) for c in cols) + r" \\"
    body = "\n".join(
        " & ".join([_tex_escape(r[0]), *[c.replace("–", "--") for c in r[1:]]]) + r" \\"
        for r in rows
    )
    return "\n".join(
        [
            r"\begin{tabular}{l" + "c" * (len(cols) - 1) + "}",
            r"\toprule",
            head,
            r"\midrule",
            body,
            r"\bottomrule",
            r"\end{tabular}",
            "",
        ]
    )


def _plot(report: Report, out: Path, which: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = report.protocol
    fig, ax = plt.subplots(figsize=(5.0, 4.0), dpi=120)
    if which == "success":
        x = np.asarray(p.success_thresholds)
        order = sorted(report.trackers.items(), key=lambda kv: -np.nan_to_num(kv[1].auc))
        for name, s in order:
            ax.plot(x, s.success_curve, label=f"{name} [AUC {_f3(s.auc)}]")
        ax.set(xlabel="Overlap threshold", ylabel="Success rate", title="Success plot")
        ax.set_xlim(0, 1)
    elif which == "prre":
        # VOT long-term: tracking precision against recall over the confidence thresholds, the
        # F-maximising point marked
        order = sorted(report.trackers.items(), key=lambda kv: -np.nan_to_num(kv[1].lt_f))
        for name, s in order:
            (line,) = ax.plot(s.lt_re_curve, s.lt_pr_curve, label=f"{name} [F {_f3(s.lt_f)}]")
            ax.plot([s.lt_recall], [s.lt_precision], "o", color=line.get_color())
        ax.set(xlabel="Tracking recall", ylabel="Tracking precision", title="Long-term Pr/Re (F)")
        ax.set_xlim(0, 1)
    else:
        x = np.asarray(p.precision_thresholds_px)
        order = sorted(report.trackers.items(), key=lambda kv: -np.nan_to_num(kv[1].precision))
        for name, s in order:
            ax.plot(x, s.precision_curve, label=f"{name} [{_f3(s.precision)}]")
        ax.set(
            xlabel="Location error threshold (px)",
            ylabel="Precision",
            title=f"Precision plot (score at {p.precision_at_px:g} px)",
        )
        ax.set_xlim(0, float(x.max()))
    ax.set_ylim(0, 1.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left" if which != "precision" else "lower right", fontsize=8)
    fig.tight_layout()
    path = out / f"{which}_plot.png"
    atomic_write(path, lambda f: fig.savefig(f, format="png"))
    plt.close(fig)
    return path


def _json_ready(report: Report) -> dict[str, object]:
    def scores(s: TrackerScores) -> dict[str, object]:
        return {
            "n_sequences": s.n_sequences,
            "n_frames": s.n_frames,
            "ao": s.ao,
            "sr": {str(k): v for k, v in s.sr.items()},
            "ao_seq_mean": s.ao_seq_mean,
            "sr_seq_mean": {str(k): v for k, v in s.sr_seq_mean.items()},
            "success_auc": s.auc,
            "success_curve": s.success_curve.tolist(),
            "precision": s.precision,
            "precision_curve": s.precision_curve.tolist(),
            "norm_precision": s.norm_precision,
            "lt_precision": s.lt_precision,
            "lt_recall": s.lt_recall,
            "lt_f": s.lt_f,
            "lt_threshold": s.lt_threshold,
            "fps": s.fps,
            "sequences": {
                q.name: {
                    "n_frames": q.n_frames,
                    "n_visible": q.n_visible,
                    "ao": q.ao,
                    "sr": {str(k): v for k, v in q.sr.items()},
                    "success_auc": q.auc,
                    "precision": q.precision,
                    "norm_precision": q.norm_precision,
                    "fps": q.fps,
                }
                for q in s.sequences
            },
        }

    return {
        "dataset": report.dataset,
        "protocol": report.protocol.to_dict(),
        "trackers": {n: scores(s) for n, s in report.trackers.items()},
        "by_tag": {t: {n: scores(s) for n, s in per.items()} for t, per in report.by_tag.items()},
    }


def _clean(obj: object) -> object:
    # JSON has no NaN/inf; write null so any JSON reader accepts the file
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def _csv_text(rows: list[list[str]]) -> str:
    buf = io.StringIO(newline="")
    csv.writer(buf).writerows(rows)
    return buf.getvalue()


def write_report(report: Report, out_dir: str | Path) -> dict[str, Path]:
    """Write ``report.md``, ``table.csv``, ``table.tex``, ``scenarios.csv``, ``scores.json`` and
    ``success_plot.png`` / ``precision_plot.png`` / ``prre_plot.png`` (long-term Pr/Re) into
    ``out_dir``; returns name → path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    # Every file through a temporary and a rename: an interrupted eval leaves old or new files,
    # never a half-written table that a later script would read.
    paths["markdown"] = atomic_write_text(out / "report.md", render_markdown(report))
    table = [MAIN_COLUMNS + EXTRA_COLUMNS[1:]]
    for main, extra in zip(main_table(report), _extra_table(report), strict=True):
        table.append([c.replace("–", "") for c in main + extra[1:]])
    paths["csv"] = atomic_write_text(out / "table.csv", _csv_text(table))
    if report.by_tag:
        head, rows = _tag_table(report)
        tag_rows = [head] + [[c.replace("–", "") for c in r] for r in rows]
        paths["scenarios"] = atomic_write_text(out / "scenarios.csv", _csv_text(tag_rows))
    paths["latex"] = atomic_write_text(out / "table.tex", render_latex(report))
    paths["json"] = atomic_write_text(
        out / "scores.json", json.dumps(_clean(_json_ready(report)), indent=1)
    )
    paths["success_plot"] = _plot(report, out, "success")
    paths["precision_plot"] = _plot(report, out, "precision")
    paths["prre_plot"] = _plot(report, out, "prre")
    log.info("report written to %s", out)
    return paths

"""Learning curves from runs' ``metrics.jsonl``: loss parts, validation IoU / AO, learning rates."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

__all__ = ["plot_learning_curves", "read_metrics"]


def read_metrics(run_dir: str | Path) -> list[dict[str, float]]:
    """The per-epoch rows of ``run_dir/metrics.jsonl`` (``FileNotFoundError`` if missing).

    Raises:
        ValueError: a line that is not a JSON object (names the file and line).
    """
    path = Path(run_dir) / "metrics.jsonl"
    rows = []
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines()):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: line {i + 1}: not JSON: {exc}") from exc
        if not isinstance(row, dict):
            raise ValueError(f"{path}: line {i + 1}: expected a JSON object")
        rows.append(row)
    return rows


def plot_learning_curves(
    run_dirs: Sequence[str | Path], out_png: str | Path, labels: Sequence[str] | None = None
) -> Path:
    """Plot training loss and validation scores of one or more runs against epochs.

    Runs given in order (e.g. phase 1 then phase 2) are drawn one after the other on a shared
    epoch axis, so a two-phase recipe reads as one curve with a marked hand-over.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(labels) if labels is not None else [Path(r).name for r in run_dirs]
    fig, (ax_loss, ax_val) = plt.subplots(1, 2, figsize=(10, 3.8))
    offset = 0.0
    for run, name in zip(run_dirs, names, strict=True):
        rows = read_metrics(run)
        ep = [offset + r["epoch"] for r in rows]
        for key, style in (
            ("train/total", "-"),
            ("train/giou", "--"),
            ("train/focal", "-."),
            ("train/score", ":"),
        ):
            ys = [r.get(key, math.nan) for r in rows]
            if any(math.isfinite(y) for y in ys):
                ax_loss.plot(ep, ys, style, label=f"{name} {key.split('/')[1]}")
        for key, style in (("val/ao", "o-"), ("val/iou", "s--"), ("val/sr50", "^:")):
            pts = [(e, r[key]) for e, r in zip(ep, rows, strict=True) if key in r]
            if pts:
                ax_val.plot(*zip(*pts, strict=True), style, label=f"{name} {key.split('/')[1]}")
        if offset:
            for ax in (ax_loss, ax_val):
                ax.axvline(offset, color="grey", lw=0.8)
        offset = ep[-1] if ep else offset
    ax_loss.set(xlabel="epoch", ylabel="training loss", yscale="log", title="training loss")
    ax_val.set(xlabel="epoch", ylabel="score", ylim=(0, 1), title="validation")
    for ax in (ax_loss, ax_val):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out

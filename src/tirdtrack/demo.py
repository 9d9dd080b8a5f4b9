"""The end-to-end demo: simulate a hard sequence, track it, score it, render a video.

``tirdtrack demo`` (the README's main-job command) runs this on a fresh clone with nothing
downloaded: the simulator makes the data and the model comes from ``tirdtrack/assets``. It goes
through the same library functions a user calls step by step (``simulate`` → ``track`` →
``eval`` → ``viz``), so it also serves as a smoke test of the whole pipeline.

This module sits above the packages (like ``cli/``), so it may import any of them.
"""

from __future__ import annotations

import logging
import shutil
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

log = logging.getLogger(__name__)

__all__ = ["DemoResult", "run_demo", "shipped_model"]

#: shipped weights, most capable first; each is ``<name>.safetensors`` + ``<name>.json``.
SHIPPED_MODELS = ("tird_fast", "stark_t_fast")


def shipped_model(name: str | None = None) -> Path | None:
    """Path of a shipped model file (``tirdtrack/assets/<name>.safetensors``), or ``None``."""
    assets = resources.files("tirdtrack") / "assets"
    for n in (name,) if name else SHIPPED_MODELS:
        p = Path(str(assets / f"{n}.safetensors"))
        if p.is_file():
            return p
    return None


@dataclass
class DemoResult:
    """Where the demo wrote its outputs and the scores it printed."""

    out_dir: Path
    sequence: Path
    results: dict[str, Path]
    report_dir: Path
    video: Path
    table_markdown: str
    seconds: dict[str, float] = field(default_factory=dict)


def run_demo(
    out_dir: str | Path,
    scenario: str = "crossing",
    seed: int = 20261213,
    n_frames: int = 150,
    model: str | Path | None = None,
    baselines: tuple[str, ...] = ("hotblob",),
    video_suffix: str = ".mp4",
    overwrite: bool = True,
) -> DemoResult:
    """Simulate ``scenario``, track it with the learned model and ``baselines``, score, render.

    Args:
        out_dir: folder for the dataset, results, report and video (recreated if ``overwrite``).
        scenario: simulator scenario (``tirdtrack simulate --list``).
        seed: simulator seed (the shipped models never saw this seed in training).
        n_frames: thermal frames at 25 fps.
        model: checkpoint (``.pt``) or exported ``.safetensors``; default the shipped model.
        baselines: classical trackers run beside the model for comparison.
        video_suffix: ``.mp4`` or ``.gif``.

    Raises:
        FileNotFoundError: no model given and none shipped.
    """
    from tirdtrack.eval.report import MAIN_COLUMNS, evaluate_results, main_table, write_report
    from tirdtrack.eval.video import VideoTrack, write_video
    from tirdtrack.io.dataset import open_sequence, write_dataset_list
    from tirdtrack.io.results import read_results
    from tirdtrack.sim.parallel import available_workers
    from tirdtrack.sim.writer import simulate_sequence
    from tirdtrack.track.registry import TrackerSpec
    from tirdtrack.track.runner import run_dataset

    out = Path(out_dir)
    model_path = Path(model) if model is not None else shipped_model()
    if model_path is None:
        raise FileNotFoundError("no model given and none shipped in tirdtrack/assets")
    if not model_path.is_file():
        raise FileNotFoundError(f"{model_path}: model file not found")
    if overwrite and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}

    t0 = time.perf_counter()
    name = f"{scenario}_{seed}"
    dataset = out / "dataset"
    seq_dir = simulate_sequence(
        dataset / name, scenario, seed, n_frames, name=name, workers=available_workers()
    )
    write_dataset_list(dataset, [name])
    seq = open_sequence(seq_dir)
    seconds["simulate"] = time.perf_counter() - t0

    specs = [TrackerSpec("net", checkpoint=model_path)] + [TrackerSpec(b) for b in baselines]
    labels = [f"TIR-D ({model_path.stem})", *baselines]
    results: dict[str, Path] = {}
    for label, spec in zip(labels, specs, strict=True):
        t0 = time.perf_counter()
        res_dir = out / "results" / (spec.name if spec.name != "net" else model_path.stem)
        run_dataset(spec, [seq], res_dir, progress=False)
        results[label] = res_dir
        seconds[f"track {label}"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    report = evaluate_results(results, [seq], dataset=str(dataset))
    report_dir = out / "report"
    write_report(report, report_dir)
    rows = main_table(report)
    table = "\n".join(
        ["| " + " | ".join(MAIN_COLUMNS) + " |", "|" + "---|" * len(MAIN_COLUMNS)]
        + ["| " + " | ".join(r) + " |" for r in rows]
    )
    seconds["eval"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    tracks = [
        VideoTrack(label, read_results(path, seq.name, len(seq))) for label, path in results.items()
    ]
    video = write_video(out / f"{name}{video_suffix}", seq, tracks)
    seconds["video"] = time.perf_counter() - t0
    log.info("demo finished: %s", {k: round(v, 2) for k, v in seconds.items()})
    return DemoResult(out, seq_dir, results, report_dir, video, table, seconds)

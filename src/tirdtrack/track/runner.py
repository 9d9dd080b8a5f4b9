"""Run a tracker over a dataset and write result files (``tirdtrack track``).

Each sequence is initialised on frame 0 with its ground-truth box and tracked to the end; the
runner writes ``<seq>.txt``, ``<seq>_confidence.value``, ``<seq>_time.txt`` and ``<seq>_range.txt``
(:mod:`tirdtrack.io.results`). Finished sequences (a box file with the right line count) are
skipped on a rerun, so an interrupted job resumes where it stopped; every finished sequence is on
disk even if a later one fails. With ``workers > 1`` sequences run in parallel processes (spawned,
so CUDA and torch threads behave), each building its tracker once from a picklable
:class:`~tirdtrack.track.registry.TrackerSpec`. Times are the seconds spent in ``initialize`` /
``track`` per frame (pytracking's convention: frame loading is not the tracker's time).
"""

from __future__ import annotations

import logging
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tirdtrack.core.errors import DatasetError
from tirdtrack.core.sequence import Sequence as TrackSequence
from tirdtrack.io.results import SequenceResult, has_results, result_paths, write_results

from .base import Tracker
from .registry import TrackerSpec, build_tracker

__all__ = ["RunSummary", "run_dataset", "track_sequence"]

log = logging.getLogger(__name__)


def track_sequence(
    tracker: Tracker,
    seq: TrackSequence,
    on_frame: Callable[[int], None] | None = None,
) -> SequenceResult:
    """Track ``seq`` from its first ground-truth box; returns boxes, scores, times, range, bearing.

    The tracker starts on frame 0 in every benchmark. A sequence that opens with the target
    hidden starts on its first frame with a box; the frames before it repeat that box with
    score 0 and time 0 (nothing was tracked there), so result files always have one finite line
    per frame.

    Raises:
        ValueError: the sequence has no ground-truth box at all.
    """
    n = len(seq)
    visible = np.flatnonzero(np.all(np.isfinite(seq.gt_xywh), axis=1))
    if not len(visible):
        raise ValueError(f"{seq.path or seq.name}: no frame has a ground-truth box to start from")
    k = int(visible[0])
    init = np.asarray(seq.gt_xywh[k], dtype=np.float64)
    wanted = tuple(m for m in (*tracker.modalities, "depth") if seq.has(m))
    boxes = np.tile(init, (n, 1))
    score = np.zeros(n)
    time_s = np.zeros(n)
    range_m = np.full(n, np.nan)
    bearing = np.full(n, np.nan)
    if on_frame is not None and k:
        on_frame(k)
    for i in range(k, n):
        frame = seq.frame(i, wanted)
        t0 = time.perf_counter()
        res = tracker.initialize(frame, init, seq.meta) if i == k else tracker.track(frame)
        time_s[i] = time.perf_counter() - t0
        boxes[i], score[i] = res.box_xywh, res.score
        range_m[i], bearing[i] = res.range_m, res.bearing_rad
        if on_frame is not None:
            on_frame(1)
    return SequenceResult(boxes, score, time_s, range_m, bearing)


@dataclass
class RunSummary:
    """What a run did: sequences tracked now, skipped as finished, and frames tracked."""

    tracked: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    frames: int = 0
    seconds: float = 0.0

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else math.nan


def _seconds(res: SequenceResult) -> float:
    return float(np.sum(res.time_s)) if res.time_s is not None else 0.0


# worker-process state: the tracker is built once per worker, not once per sequence
_WORKER_TRACKER: Tracker | None = None


def _worker_init(spec: TrackerSpec, threads: int) -> None:
    global _WORKER_TRACKER
    import torch

    torch.set_num_threads(threads)
    _WORKER_TRACKER = build_tracker(spec)


def _check_inside(out: Path, seq_name: str) -> None:
    """Refuse a sequence whose result files would not land directly inside ``out``.

    ``result_paths`` already refuses names that are not one path component; this also resolves
    symlinks, so a planted ``<out>/<name>.txt -> /elsewhere`` link is not written through.
    """
    root = out.resolve()
    for p in result_paths(out, seq_name).values():
        if p.is_symlink() or p.resolve().parent != root:
            raise DatasetError(
                p, f"result file of sequence {seq_name!r} would be written outside {out}"
            )


def _worker_run(seq_path: str, out_dir: str) -> tuple[str, int, float]:
    from tirdtrack.io.dataset import open_sequence

    assert _WORKER_TRACKER is not None
    seq = open_sequence(seq_path)
    _check_inside(Path(out_dir), seq.name)
    res = track_sequence(_WORKER_TRACKER, seq)
    write_results(out_dir, seq.name, res)
    return seq.name, len(seq), _seconds(res)


def run_dataset(
    spec: TrackerSpec,
    sequences: Sequence[TrackSequence],
    out_dir: str | Path,
    workers: int = 1,
    overwrite: bool = False,
    progress: bool = True,
) -> RunSummary:
    """Track every sequence and write its result files into ``out_dir``.

    Args:
        spec: which tracker (built once per process).
        sequences: opened sequences; with ``workers > 1`` each must have a ``path`` to reopen.
        out_dir: results folder (created).
        workers: parallel processes over sequences (1 = in this process).
        overwrite: track sequences that already have complete results again.
        progress: show a tqdm bar over frames.
    """
    from tqdm import tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = RunSummary()
    todo = []
    for seq in sequences:
        _check_inside(out, seq.name)
        if not overwrite and has_results(out, seq.name, len(seq)):
            summary.skipped.append(seq.name)
        else:
            todo.append(seq)
    if summary.skipped:
        log.info("%d sequences already finished in %s, skipped", len(summary.skipped), out)
    total = sum(len(s) for s in todo)
    bar = tqdm(total=total, unit="frame", disable=not progress or not todo, desc=spec.name)
    try:
        if workers <= 1 or len(todo) <= 1:
            tracker = build_tracker(spec)
            for seq in todo:
                res = track_sequence(tracker, seq, bar.update)
                write_results(out, seq.name, res)
                summary.tracked.append(seq.name)
                summary.frames += len(seq)
                summary.seconds += _seconds(res)
                log.info("%s: %d frames, %.1f s in the tracker", seq.name, len(seq), _seconds(res))
        else:
            missing = [s.name for s in todo if not s.path]
            if missing:
                raise ValueError(
                    f"workers > 1 needs sequences read from disk; no path for {missing}"
                )
            import os

            # split the cores between workers (torch would give each all of them), and spawn:
            # forking a process that already holds torch/CUDA state is unsafe
            threads = max(1, (os.cpu_count() or 1) // workers)
            ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(
                workers, mp_context=ctx, initializer=_worker_init, initargs=(spec, threads)
            ) as pool:
                futures = [pool.submit(_worker_run, str(s.path), str(out)) for s in todo]
                for fut in as_completed(futures):
                    name, n, seconds = fut.result()
                    bar.update(n)
                    summary.tracked.append(name)
                    summary.frames += n
                    summary.seconds += seconds
    finally:
        bar.close()
    return summary

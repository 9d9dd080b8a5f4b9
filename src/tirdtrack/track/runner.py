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

from tirdtrack.core.sequence import Sequence as TrackSequence
from tirdtrack.io.results import SequenceResult, has_results, write_results

from .base import Tracker
from .proposals import Proposal, choose_proposal, thermal_proposals
from .registry import TrackerSpec, build_tracker

__all__ = ["RunSummary", "run_dataset", "track_sequence"]

log = logging.getLogger(__name__)


def track_sequence(
    tracker: Tracker,
    seq: TrackSequence,
    on_frame: Callable[[int], None] | None = None,
    init: str | None = None,
    on_start: Callable[[int, Proposal], None] | None = None,
) -> SequenceResult:
    """Track ``seq`` from its first ground-truth box; returns boxes, scores, times, range, bearing.

    With ``init`` (``nearest``, ``center`` or ``largest``; issue 17) no box is given: from the
    same first frame on, the thermal person proposals of each frame are listed until one is
    found, the tracker starts on the one ``init`` picks (``proposals.choose_proposal``), and
    ``on_start(frame index, proposal)`` reports it. The ground truth is then used only to know
    where scoring starts.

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
    wanted = tuple(m for m in (*tracker.modalities, "depth") if seq.has(m))
    if init is None:
        start = np.asarray(seq.gt_xywh[k], dtype=np.float64)
    else:
        k, start = _proposal_start(seq, k, init, on_start)
    boxes = np.tile(start, (n, 1))
    score = np.zeros(n)
    time_s = np.zeros(n)
    range_m = np.full(n, np.nan)
    bearing = np.full(n, np.nan)
    if on_frame is not None and k:
        on_frame(k)
    for i in range(k, n):
        frame = seq.frame(i, wanted)
        t0 = time.perf_counter()
        res = tracker.initialize(frame, start, seq.meta) if i == k else tracker.track(frame)
        time_s[i] = time.perf_counter() - t0
        boxes[i], score[i] = res.box_xywh, res.score
        range_m[i], bearing[i] = res.range_m, res.bearing_rad
        if on_frame is not None:
            on_frame(1)
    return SequenceResult(boxes, score, time_s, range_m, bearing)


def _proposal_start(
    seq: TrackSequence, first: int, mode: str, on_start: Callable[[int, Proposal], None] | None
) -> tuple[int, np.ndarray]:
    """The first frame from ``first`` on with a person proposal, and the box ``mode`` picks."""
    wanted = tuple(m for m in ("tir", "depth") if seq.has(m))
    size = (seq.meta.width, seq.meta.height)
    for i in range(first, len(seq)):
        frame = seq.frame(i, wanted)
        if frame.tir is None:
            break
        chosen = choose_proposal(
            thermal_proposals(frame.tir, frame.depth_m, seq.meta.camera), mode, size
        )
        if chosen is not None:
            if on_start is not None:
                on_start(i, chosen)
            return i, chosen.box_xywh.astype(np.float64)
    raise ValueError(f"{seq.path or seq.name}: --init {mode}: no person found in any frame")


@dataclass
class RunSummary:
    """What a run did: sequences tracked now, skipped as finished, and frames tracked."""

    tracked: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    frames: int = 0
    seconds: float = 0.0
    #: ``--init``: sequence → (start frame, chosen box, its depth in m or NaN)
    starts: dict[str, tuple[int, list[float], float]] = field(default_factory=dict)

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


def _worker_run(
    seq_path: str, out_dir: str, init: str | None = None
) -> tuple[str, int, float, tuple[int, list[float], float] | None]:
    from tirdtrack.io.dataset import open_sequence

    assert _WORKER_TRACKER is not None
    seq = open_sequence(seq_path)
    started: list[tuple[int, list[float], float]] = []
    res = track_sequence(
        _WORKER_TRACKER,
        seq,
        init=init,
        on_start=lambda i, p: started.append((i, p.box_xywh.tolist(), p.depth_m)),
    )
    write_results(out_dir, seq.name, res)
    return seq.name, len(seq), _seconds(res), started[0] if started else None


def run_dataset(
    spec: TrackerSpec,
    sequences: Sequence[TrackSequence],
    out_dir: str | Path,
    workers: int = 1,
    overwrite: bool = False,
    progress: bool = True,
    init: str | None = None,
) -> RunSummary:
    """Track every sequence and write its result files into ``out_dir``.

    Args:
        spec: which tracker (built once per process).
        sequences: opened sequences; with ``workers > 1`` each must have a ``path`` to reopen.
        out_dir: results folder (created).
        workers: parallel processes over sequences (1 = in this process).
        overwrite: track sequences that already have complete results again.
        progress: show a tqdm bar over frames.
        init: start without the ground-truth box, on the person proposal this picks
            (``nearest``, ``center``, ``largest``; see :func:`track_sequence`); the choices are
            in the summary's ``starts``.
    """
    from tqdm import tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = RunSummary()
    todo = []
    for seq in sequences:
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

                def started(i: int, p: Proposal, name: str = seq.name) -> None:
                    summary.starts[name] = (i, p.box_xywh.tolist(), p.depth_m)

                res = track_sequence(tracker, seq, bar.update, init, started)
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
                futures = [pool.submit(_worker_run, str(s.path), str(out), init) for s in todo]
                for fut in as_completed(futures):
                    name, n, seconds, start = fut.result()
                    if start is not None:
                        summary.starts[name] = start
                    bar.update(n)
                    summary.tracked.append(name)
                    summary.frames += n
                    summary.seconds += seconds
    finally:
        bar.close()
    return summary

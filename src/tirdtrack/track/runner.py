"""Run a tracker over a dataset and write result files (``tirdtrack track``).

Each sequence is initialised on frame 0 with its ground-truth box and tracked to the end; the
runner writes ``<seq>.txt``, ``<seq>_confidence.value``, ``<seq>_time.txt`` and ``<seq>_range.txt``
(:mod:`tirdtrack.io.results`) and keeps ``manifest.json``: the run's identity (tracker, model
checksum, options, device) and, per finished sequence, its length and ground-truth checksum. A
rerun skips a sequence only if the manifest's run equals this one, lists the sequence unchanged,
and its result files parse with one line per frame; anything else is tracked again (the log
says why), so an interrupted job resumes where it stopped and a changed tracker or model never
reuses old results. Every finished sequence is on disk even if a later one fails. With
``workers > 1`` sequences run in parallel processes (spawned, so CUDA and torch threads behave),
each building its tracker once from a picklable :class:`~tirdtrack.track.registry.TrackerSpec`.
Times are the seconds spent in ``initialize`` / ``track`` per frame (pytracking's convention:
frame loading is not the tracker's time).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack import __version__
from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.errors import DatasetError, load_json_bounded
from tirdtrack.core.sequence import Sequence as TrackSequence
from tirdtrack.io.results import SequenceResult, read_results, result_paths, write_results

from .base import Tracker
from .proposals import Proposal, choose_proposal, thermal_proposals
from .registry import TrackerSpec, build_tracker

__all__ = [
    "MANIFEST_FILE",
    "RunSummary",
    "model_sha256",
    "run_dataset",
    "run_identity",
    "sequence_identity",
    "track_sequence",
]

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
    """What a run did: sequences tracked now, skipped as finished (and verified), redone, and
    frames tracked."""

    tracked: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    #: sequences that had results which could not be reused → the reason
    redone: dict[str, str] = field(default_factory=dict)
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


#: the results folder's record of what produced its files (docs/tracking.md, "Resuming").
MANIFEST_FILE = "manifest.json"
_MANIFEST_FORMAT = "tirdtrack-results"


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def model_sha256(checkpoint: str | Path | None) -> str | None:
    """SHA-256 of a tracker's model files: the checkpoint (every file of it, for a folder) and
    its JSON sidecar; ``None`` without a checkpoint."""
    if checkpoint is None:
        return None
    path = Path(checkpoint)
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    side = path.with_suffix(".json")
    if path.is_file() and side.is_file() and side != path:
        files.append(side)
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f.relative_to(path) if path.is_dir() else f.name}|".encode())
        h.update(_file_sha256(f).encode())
    return h.hexdigest()


def run_identity(spec: TrackerSpec) -> dict[str, Any]:
    """What decides a tracker's output: name, model checksum, options and device (as JSON).

    Two runs with equal identities write the same result files, so only their results may be
    reused on a resume.
    """
    ident = {
        "tracker": spec.name,
        "model_sha256": model_sha256(spec.checkpoint),
        "options": dict(spec.options),
        "device": spec.device,
    }
    # Normalised through JSON (tuples → lists, enums/paths → str), as it is compared to the file.
    return dict(json.loads(json.dumps(ident, sort_keys=True, default=str)))


def sequence_identity(seq: TrackSequence) -> dict[str, Any]:
    """What decides a sequence's results besides the tracker: its length and ground truth
    (the start box). The folder is not part of it: a dataset that moved keeps its results."""
    gt = np.ascontiguousarray(seq.gt_xywh, dtype=np.float64)
    return {"n_frames": len(seq), "gt_sha256": hashlib.sha256(gt.tobytes()).hexdigest()}


def _read_manifest(out: Path) -> dict[str, Any] | None:
    path = out / MANIFEST_FILE
    if not path.exists():
        return None
    try:
        d = load_json_bounded(path, 64 << 20)
    except DatasetError as exc:
        log.warning("%s; results in %s are not reused", exc, out)
        return None
    ok = (
        isinstance(d, dict)
        and d.get("format") == _MANIFEST_FORMAT
        and isinstance(d.get("run"), dict)
        and isinstance(d.get("sequences"), dict)
    )
    if not ok:
        log.warning("%s: not a results manifest; results in %s are not reused", path, out)
        return None
    return d


def _write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    atomic_write_text(out / MANIFEST_FILE, json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def _reuse_fault(
    out: Path, manifest: dict[str, Any] | None, run: dict[str, Any], seq: TrackSequence
) -> str | None:
    """Why the results of ``seq`` in ``out`` cannot be reused (``None``: they can)."""
    if not result_paths(out, seq.name)["boxes"].is_file():
        return "no results yet"
    if manifest is None:
        return f"no {MANIFEST_FILE} says which tracker wrote the results"
    if manifest["run"] != run:
        old = manifest["run"]
        diff = sorted(k for k in set(old) | set(run) if old.get(k) != run.get(k))
        return f"the results were written by another run (differs in {', '.join(diff)})"
    entry = manifest["sequences"].get(seq.name)
    if entry is None:
        return f"{MANIFEST_FILE} does not list it as finished"
    if entry != sequence_identity(seq):
        return "the sequence changed since (its length or ground truth)"
    try:
        read_results(out, seq.name, len(seq))
    except DatasetError as exc:
        return f"its result files do not parse ({exc})"
    return None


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


def _worker_run(
    seq_path: str, out_dir: str, init: str | None = None
) -> tuple[str, int, float, tuple[int, list[float], float] | None]:
    from tirdtrack.io.dataset import open_sequence

    assert _WORKER_TRACKER is not None
    seq = open_sequence(seq_path)
    _check_inside(Path(out_dir), seq.name)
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
    run = run_identity(spec)
    manifest = _read_manifest(out)
    todo = []
    for seq in sequences:
        _check_inside(out, seq.name)
        why = _reuse_fault(out, manifest, run, seq)
        if overwrite and why is None:
            why = "--overwrite"
        if why is None:
            summary.skipped.append(seq.name)
        else:
            if why != "no results yet":
                log.warning("%s: tracking again: %s", seq.name, why)
                summary.redone[seq.name] = why
            todo.append(seq)
    if summary.skipped:
        log.info("%d sequences already finished in %s, skipped", len(summary.skipped), out)
    # The manifest is rewritten before tracking: entries of another run, or of sequences about
    # to be redone, must not vouch for files that are being replaced. Entries of this run for
    # sequences not in this call stay (a later call on them may skip them).
    redo = {s.name for s in todo}
    keep = (
        {n: e for n, e in manifest["sequences"].items() if n not in redo}
        if manifest is not None and manifest["run"] == run
        else {}
    )
    manifest = {
        "format": _MANIFEST_FORMAT,
        "version": 1,
        "run": run,
        "tirdtrack": __version__,
        "sequences": keep,
    }
    _write_manifest(out, manifest)
    by_name = {s.name: s for s in todo}

    def finished(name: str) -> None:
        manifest["sequences"][name] = sequence_identity(by_name[name])
        _write_manifest(out, manifest)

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
                finished(seq.name)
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
                    finished(name)
                    if start is not None:
                        summary.starts[name] = start
                    bar.update(n)
                    summary.tracked.append(name)
                    summary.frames += n
                    summary.seconds += seconds
    finally:
        bar.close()
    return summary

"""Frames of one simulated sequence rendered by worker processes, handed back in frame order.

Every frame of a :class:`~.simulator.Simulator` is a function of its index alone (its noise
generator is seeded per frame; a chunk's first sweeps are cast again), except the AGC video,
which adapts from frame to frame: callers keep the AGC in their own process and apply it in
order. Workers are forked, so they start in milliseconds with the parent's simulator (scene
tables, static render, LiDAR sector cache) already built; each renders a contiguous chunk of
frames and passes every frame to ``job``, whose small result (boxes, not images: the images are
written by the job itself) comes back to the parent. One worker, or a platform without
``fork``, renders in-process through the same ``job``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator
from itertools import pairwise
from typing import Any

from .simulator import SimFrame, Simulator

__all__ = ["available_workers", "map_frames"]

#: (simulator, job) of the running map, inherited by the forked workers
_STATE: tuple[Simulator, Callable[[SimFrame], Any]] | None = None


def available_workers(cap: int = 4) -> int:
    """The CPUs this process may run on, at most ``cap`` (the CLI's default ``--workers``)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(cap, n))


def _chunk(bounds: tuple[int, int]) -> list[Any]:
    assert _STATE is not None
    sim, job = _STATE
    start, stop = bounds
    return [job(f) for f in sim.frames(stop, start)]


def map_frames(
    sim: Simulator, n_frames: int, job: Callable[[SimFrame], Any], workers: int = 1
) -> Iterator[Any]:
    """``job(frame)`` for frames ``0..n_frames-1`` of ``sim``, yielded in frame order.

    ``workers > 1`` forks that many processes, each rendering contiguous chunks (two per
    worker: a chunk re-casts its first LiDAR sweeps, so chunks are kept long). ``job`` runs in
    the workers and must return something picklable; an exception in it is raised here.
    """
    global _STATE
    workers = min(int(workers), max(1, n_frames // 8))
    if workers <= 1 or "fork" not in mp.get_all_start_methods():
        for f in sim.frames(n_frames):
            yield job(f)
        return
    n_chunks = 2 * workers
    edges = [round(k * n_frames / n_chunks) for k in range(n_chunks + 1)]
    chunks = [(a, b) for a, b in pairwise(edges) if b > a]
    _STATE = (sim, job)
    try:
        with mp.get_context("fork").Pool(workers) as pool:
            for results in pool.imap(_chunk, chunks):
                yield from results
    finally:
        _STATE = None

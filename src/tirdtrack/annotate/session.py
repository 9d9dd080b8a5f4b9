"""The annotation session: keyframes, tracker runs in a background thread, autosave.

One :class:`AnnotationSession` serves every sequence of a dataset. All state sits behind one lock;
the HTTP handlers (many threads) only read and edit it under that lock, and never track: one
worker thread runs the tracker over the runs the keyframes need (:func:`~.state.needed_runs`),
newest need first, writing each frame's result as it comes so the page shows the boxes filling in,
and stopping a run as soon as an edit makes it unnecessary. A second thread autosaves.

Durability: an edit is appended to the sequence's journal and fsync'd before the call returns
(the page's request is answered after that), so a crash, a killed server or a closed tab loses no
acknowledged edit; ``groundtruth.txt``, ``keyframes.json`` and the run cache are rewritten
atomically by the autosave (``autosave_idle_s`` after the last change, and at least every
``autosave_max_s`` while tracking goes on), on :meth:`save` and on :meth:`close`.
"""

from __future__ import annotations

import logging
import math
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Sequence as Seq
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.core.sequence import Sequence
from tirdtrack.io.sequence_folder import GROUNDTRUTH_FILE
from tirdtrack.track.base import Tracker

from .state import (
    Keyframe,
    MergeConfig,
    MergedTrack,
    Run,
    RunKey,
    RunNeed,
    check_box,
    merge,
    needed_runs,
)
from .store import (
    JOURNAL_FILE,
    KEYFRAMES_FILE,
    TRACKS_FILE,
    Journal,
    SequenceLock,
    apply_edit,
    backup_groundtruth,
    read_keyframes,
    read_tracks,
    write_groundtruth_atomic,
    write_keyframes,
    write_tracks,
)

__all__ = ["AnnotationSession", "SessionConfig", "TrackerChoice"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SessionConfig:
    """Session behaviour.

    Attributes:
        merge: how forward and backward runs combine (:class:`~.state.MergeConfig`).
        autosave_idle_s: save this long after the last change.
        autosave_max_s: while changes keep coming (tracking), save at least this often.
        spare_runs: runs no keyframe needs any more kept per sequence (undoing a deletion
            reuses them), least recently needed dropped first.
    """

    merge: MergeConfig = field(default_factory=MergeConfig)
    autosave_idle_s: float = 2.0
    autosave_max_s: float = 15.0
    spare_runs: int = 32


@dataclass(frozen=True)
class TrackerChoice:
    """The tracker a sequence is annotated with: a label for the page, the built tracker, and
    an identity (name, weights hash, options) that keys the run cache."""

    label: str
    tracker: Tracker
    tracker_id: str


class _SeqState:
    """Everything the session holds for one sequence (guarded by the session lock)."""

    def __init__(self, index: int, seq: Sequence, folder: Path, choice: TrackerChoice) -> None:
        self.index = index
        self.seq = seq
        self.folder = folder
        self.choice = choice
        self.n = len(seq)
        self.width, self.height = seq.meta.width, seq.meta.height
        self.keyframes: dict[int, Keyframe] = {}
        self.runs: OrderedDict[RunKey, Run] = OrderedDict()
        self.needs: dict[RunKey, RunNeed] = {}
        self.stamps: dict[RunKey, int] = {}
        #: runs that failed: the message and the step (frames past the start) that failed
        self.failed: dict[RunKey, tuple[str, int]] = {}
        self.revision = 0
        self.saved_revision = 0
        self.saved_at: float | None = None
        self.save_error: str | None = None
        self.error: str | None = None
        self.dirty_since: float | None = None
        self.last_change = 0.0
        self.tracks_changed = False
        self.merged: MergedTrack | None = None
        self.journal = Journal(folder / JOURNAL_FILE, self.n, self.width, self.height)
        self.lock = SequenceLock(folder)


class AnnotationSession:
    """Keyframes and tracker runs of a dataset's sequences; see the module docstring.

    Args:
        sequences: the sequences, each opened from its folder in the project's layout.
        choices: the tracker for each sequence (same order).
        cfg: session settings.

    Raises:
        ValueError: a sequence folder is locked by another annotator, or its keyframes or
            journal are malformed (the message names the file).
    """

    def __init__(
        self,
        sequences: Seq[Sequence],
        choices: Seq[TrackerChoice],
        cfg: SessionConfig = SessionConfig(),
    ) -> None:
        if len(sequences) != len(choices):
            raise ValueError("one tracker choice per sequence is needed")
        self.cfg = cfg
        self.token = secrets.token_hex(8)
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._save_lock = threading.Lock()
        self._stop = False
        self._stopped = threading.Event()
        self._closed = False
        self._threads: list[threading.Thread] = []
        self.version = 0
        self._stamp = 0
        #: (sequence index, run key, frames done) whose state the tracker holds right now
        self._live: tuple[int, RunKey, int] | None = None
        #: step of the run being tracked (0 = its start frame), named when it fails
        self._step = 0
        self._done_frames = 0
        self._fps = math.nan
        self._running: dict[str, Any] | None = None
        self.frames_tracked = 0
        self._seqs: list[_SeqState] = []
        try:
            for i, (seq, choice) in enumerate(zip(sequences, choices, strict=True)):
                if not seq.path:
                    raise ValueError(f"{seq.name}: annotating needs a sequence read from a folder")
                st = _SeqState(i, seq, Path(seq.path), choice)
                st.lock.acquire()
                self._seqs.append(st)
                self._load(st)
        except BaseException:
            for st in self._seqs:
                st.lock.release()
            raise

    # -- loading -----------------------------------------------------------------------------
    def _load(self, st: _SeqState) -> None:
        snap = read_keyframes(st.folder / KEYFRAMES_FILE, st.n, st.width, st.height)
        if snap is not None:
            st.keyframes = dict(snap.keyframes)
            st.revision = st.saved_revision = snap.revision
        replayed = 0
        for entry in st.journal.read():
            if entry["rev"] <= st.revision:
                continue  # already in the snapshot (a crash between its rename and the trim)
            apply_edit(st.keyframes, entry)
            st.revision = entry["rev"]
            replayed += 1
        if replayed:
            log.info("%s: replayed %d edits from %s", st.folder, replayed, JOURNAL_FILE)
            st.dirty_since = time.monotonic()
        runs = read_tracks(st.folder / TRACKS_FILE, st.choice.tracker_id, st.n)
        st.runs = OrderedDict(runs)
        self._update_needs(st)
        if not (st.folder / KEYFRAMES_FILE).exists() and st.keyframes:
            st.dirty_since = time.monotonic()

    # -- threads -----------------------------------------------------------------------------
    def start(self) -> None:
        """Start the tracking worker and the autosave thread."""
        for target, name in ((self._worker, "annotate-track"), (self._autosaver, "annotate-save")):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)

    def close(self) -> None:
        """Stop the threads, save every sequence with changes, release the folder locks (once;
        later calls do nothing)."""
        if self._closed:
            return
        self._closed = True
        with self._cond:
            self._stop = True
            self._stopped.set()
            self._cond.notify_all()
        for t in self._threads:
            t.join(timeout=30)
        try:
            for st in self._seqs:
                if st.dirty_since is not None or st.revision > st.saved_revision:
                    self._save(st)
        finally:
            for st in self._seqs:
                st.lock.release()

    # -- queries -----------------------------------------------------------------------------
    @property
    def n_sequences(self) -> int:
        return len(self._seqs)

    def _get(self, index: int) -> _SeqState:
        if not 0 <= index < len(self._seqs):
            raise KeyError(f"sequence {index} does not exist (0..{len(self._seqs) - 1})")
        return self._seqs[index]

    def sequence(self, index: int) -> Sequence:
        return self._get(index).seq

    def describe(self) -> list[dict[str, Any]]:
        """What the page needs to know about each sequence (JSON-ready)."""
        return [
            {
                "id": st.index,
                "name": st.seq.name,
                "n_frames": st.n,
                "width": st.width,
                "height": st.height,
                "fps": st.seq.meta.fps,
                "modalities": list(st.seq.modalities),
                "tracker": st.choice.label,
            }
            for st in self._seqs
        ]

    def merged(self, index: int) -> MergedTrack:
        """The current per-frame annotation of sequence ``index``."""
        with self._lock:
            return self._merged(self._get(index))

    def _merged(self, st: _SeqState) -> MergedTrack:
        if st.merged is None:
            st.merged = merge(st.keyframes, st.runs, st.n, self.cfg.merge)
        return st.merged

    def keyframes(self, index: int) -> list[Keyframe]:
        with self._lock:
            st = self._get(index)
            return [st.keyframes[k] for k in sorted(st.keyframes)]

    def annotation(self, index: int) -> dict[str, Any]:
        """Keyframes, one box / score / status per frame, revisions (JSON-ready)."""
        with self._lock:
            st = self._get(index)
            m = self._merged(st)
            boxes = [
                None if not np.isfinite(b[0]) else [round(float(v), 3) for v in b]
                for b in m.boxes_xywh
            ]
            scores = [None if not np.isfinite(s) else round(float(s), 4) for s in m.scores]
            return {
                "id": st.index,
                "version": self.version,
                "revision": st.revision,
                "saved_revision": st.saved_revision,
                "keyframes": [st.keyframes[k].to_json() for k in sorted(st.keyframes)],
                "boxes": boxes,
                "scores": scores,
                "status": m.status,
                "error": st.error,
            }

    def progress(self) -> dict[str, Any]:
        """Tracking progress and save state, cheap enough to poll several times a second."""
        with self._lock:
            remaining = sum(self._remaining(st) for st in self._seqs)
            done = self._done_frames
            return {
                "session": self.token,
                "version": self.version,
                "tracking": remaining > 0,
                "done": done,
                "remaining": remaining,
                "fraction": done / (done + remaining) if done + remaining else 1.0,
                "fps": None if not math.isfinite(self._fps) else round(self._fps, 1),
                "running": self._running,
                "frames_tracked": self.frames_tracked,
                "sequences": [
                    {
                        "id": st.index,
                        "revision": st.revision,
                        "saved_revision": st.saved_revision,
                        "unsaved": st.dirty_since is not None,
                        "saved_at": st.saved_at,
                        "save_error": st.save_error,
                        "error": st.error,
                    }
                    for st in self._seqs
                ],
            }

    def _remaining(self, st: _SeqState) -> int:
        total = 0
        for key, need in st.needs.items():
            if key in st.failed:
                continue
            run = st.runs.get(key)
            total += max(0, need.length - (run.done if run is not None else 0))
        return total

    # -- edits -------------------------------------------------------------------------------
    def set_keyframe(self, index: int, frame: int, box_xywh: Seq[float] | None) -> dict[str, Any]:
        """Make ``frame`` a keyframe with this box (``None``: target absent from here).

        Raises:
            KeyError: no such sequence. ValueError: a bad frame or box (the message says which).
        """
        with self._cond:
            st = self._get(index)
            self._check_frame(st, frame)
            where = f"{st.seq.name}: frame {frame}"
            box = None if box_xywh is None else check_box(box_xywh, st.width, st.height, where)
            old = st.keyframes.get(frame)
            if old is not None and old.box_xywh == box:
                return self._ack(st)
            entry: dict[str, Any] = {"rev": st.revision + 1, "frame": frame}
            if box is None:
                entry["op"] = "absent"
            else:
                entry["op"], entry["box_xywh"] = "set", list(box)
            self._commit(st, entry)
            return self._ack(st)

    def delete_keyframe(self, index: int, frame: int) -> dict[str, Any]:
        """Remove the keyframe at ``frame`` (ValueError if there is none)."""
        with self._cond:
            st = self._get(index)
            self._check_frame(st, frame)
            if frame not in st.keyframes:
                raise ValueError(f"{st.seq.name}: frame {frame} is not a keyframe")
            self._commit(st, {"rev": st.revision + 1, "op": "delete", "frame": frame})
            return self._ack(st)

    def _check_frame(self, st: _SeqState, frame: Any) -> None:
        if not isinstance(frame, int) or isinstance(frame, bool) or not 0 <= frame < st.n:
            raise ValueError(f"{st.seq.name}: frame {frame!r} out of range 0..{st.n - 1}")

    def _commit(self, st: _SeqState, entry: dict[str, Any]) -> None:
        # durable first: the edit is acknowledged only once it is on disk
        st.journal.append(entry)
        apply_edit(st.keyframes, entry)
        st.revision = entry["rev"]
        self._update_needs(st)
        self._touch(st)

    def _ack(self, st: _SeqState) -> dict[str, Any]:
        return {"id": st.index, "revision": st.revision, "version": self.version}

    def _touch(self, st: _SeqState) -> None:
        now = time.monotonic()
        st.merged = None
        st.last_change = now
        if st.dirty_since is None:
            st.dirty_since = now
        self.version += 1
        self._cond.notify_all()

    def _update_needs(self, st: _SeqState) -> None:
        needs = {need.key: need for need in needed_runs(st.keyframes, st.n)}
        for key in needs:
            if key not in st.needs:
                self._stamp += 1
                st.stamps[key] = self._stamp
        st.needs = needs
        # a failure matters while the need still reaches the frame that failed
        st.failed = {k: v for k, v in st.failed.items() if k in needs and needs[k].length >= v[1]}
        st.stamps = {k: v for k, v in st.stamps.items() if k in needs}
        if not st.failed:
            st.error = None
        spare = [k for k in st.runs if k not in needs]
        for key in spare[: max(0, len(spare) - self.cfg.spare_runs)]:
            del st.runs[key]
        for key in needs:
            if key in st.runs:
                st.runs.move_to_end(key)

    # -- tracking ----------------------------------------------------------------------------
    def _next_job(self) -> tuple[_SeqState, RunNeed] | None:
        best: tuple[int, _SeqState, RunNeed] | None = None
        for st in self._seqs:
            for key, need in st.needs.items():
                run = st.runs.get(key)
                if key in st.failed or (run is not None and run.satisfies(need)):
                    continue
                stamp = st.stamps.get(key, 0)
                if best is None or stamp > best[0]:
                    best = (stamp, st, need)
        return None if best is None else (best[1], best[2])

    def _worker(self) -> None:
        while True:
            with self._cond:
                if self._stop:
                    return
                job = self._next_job()
                if job is None:
                    self._done_frames = 0
                    self._running = None
                    self._cond.wait(0.5)
                    continue
            st, need = job
            try:
                self._track(st, need.key)
            except Exception as exc:
                # a corrupt frame or a tracker failure stops this run only; the page shows it
                msg = f"{st.seq.name}: tracking from frame {need.key.start} failed: {exc}"
                log.exception("%s", msg)
                with self._cond:
                    self._live = None
                    self._running = None
                    st.failed[need.key] = (msg, self._step)
                    st.error = msg
                    self._touch(st)

    def _track(self, st: _SeqState, key: RunKey) -> None:
        tracker = st.choice.tracker
        seq = st.seq
        wanted = tuple(m for m in (*tracker.modalities, "depth") if seq.has(m))
        with self._cond:
            old = st.runs.get(key)
            # the tracker still holds the state where this run stopped: continue, do not restart
            resume = old is not None and self._live == (st.index, key, old.done)
            work = old if resume and old is not None else Run(key)
            self._live = None
        self._step = 0
        if not resume:
            frame = seq.frame(key.start, wanted)
            tracker.initialize(frame, np.asarray(key.box_xywh), seq.meta)
        while True:
            with self._cond:
                need = st.needs.get(key)
                self._live = (st.index, key, work.done)
                if self._stop or need is None or work.done >= need.length:
                    self._running = None
                    return
                shown = st.runs.get(key)
                # re-tracking a prefix an earlier run already shows adds nothing new to see
                fresh = shown is None or work.done >= shown.done
                i = key.start + key.direction * (work.done + 1)
                self._running = {
                    "id": st.index,
                    "start": key.start,
                    "direction": key.direction,
                    "frame": i,
                }
                capacity = need.length
                self._live = None
                self._step = work.done + 1
            t0 = time.perf_counter()
            res = tracker.track(seq.frame(i, wanted))
            dt = max(time.perf_counter() - t0, 1e-6)
            with self._cond:
                work.append(res.box_xywh, res.score, capacity)
                shown = st.runs.get(key)
                if shown is not work and (shown is None or work.done > shown.done):
                    st.runs[key] = work
                if fresh:
                    self._done_frames += 1
                self.frames_tracked += 1
                rate = 1.0 / dt
                self._fps = rate if not math.isfinite(self._fps) else 0.9 * self._fps + 0.1 * rate
                st.tracks_changed = True
                self._touch(st)

    # -- saving ------------------------------------------------------------------------------
    def _autosaver(self) -> None:
        # wakes on its own clock, not on the condition every tracked frame notifies
        while not self._stopped.wait(0.5):
            with self._cond:
                now = time.monotonic()
                due = [
                    st
                    for st in self._seqs
                    if st.dirty_since is not None
                    and (
                        now - st.last_change >= self.cfg.autosave_idle_s
                        or now - st.dirty_since >= self.cfg.autosave_max_s
                    )
                ]
            for st in due:
                self._save(st)

    def save(self, index: int | None = None) -> list[Path]:
        """Write ``groundtruth.txt`` and ``keyframes.json`` (and the run cache) now; returns
        the ground-truth files written."""
        targets = self._seqs if index is None else [self._get(index)]
        return [p for st in targets if (p := self._save(st)) is not None]

    def _save(self, st: _SeqState) -> Path | None:
        with self._save_lock:
            with self._lock:
                rev = st.revision
                keyframes = list(st.keyframes.values())
                boxes = self._merged(st).boxes_xywh.copy()
                status = self._merged(st).status
                runs = None
                if st.tracks_changed:
                    runs = [
                        Run(r.key, r.boxes_xywh[: r.done].copy(), r.scores[: r.done].copy(), r.done)
                        for r in st.runs.values()
                    ]
                had_dirty = st.dirty_since
                st.dirty_since = None
                st.tracks_changed = False
            info = {
                "tracker": st.choice.label,
                "tracker_id": st.choice.tracker_id,
                "merge": {
                    "agree_iou": self.cfg.merge.agree_iou,
                    "low_score": self.cfg.merge.low_score,
                },
                "frames": {c: status.count(c) for c in sorted(set(status))},
            }
            try:
                if not (st.folder / KEYFRAMES_FILE).exists():
                    backup_groundtruth(st.folder)
                gt = write_groundtruth_atomic(st.folder / GROUNDTRUTH_FILE, boxes)
                write_keyframes(st.folder / KEYFRAMES_FILE, st.seq.name, st.n, rev, keyframes, info)
                if runs is not None:
                    write_tracks(st.folder / TRACKS_FILE, st.choice.tracker_id, runs)
            except (OSError, ValueError) as exc:
                msg = f"{st.folder}: saving failed: {exc}"
                log.error("%s", msg)
                with self._lock:
                    st.save_error = msg
                    st.dirty_since = had_dirty or time.monotonic()
                    st.tracks_changed = st.tracks_changed or runs is not None
                    self.version += 1
                return None
            with self._lock:
                st.journal.keep_after(rev)
                st.saved_revision = max(st.saved_revision, rev)
                st.saved_at = time.time()
                st.save_error = None
                self.version += 1
            log.debug("%s: saved revision %d", st.folder, rev)
            return gt

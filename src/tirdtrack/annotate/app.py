"""Open a dataset for annotation: sequences, one tracker per sequence, renderers.

The tracker comes from the public tracker API (``build_tracker(TrackerSpec)``,
``Tracker.initialize/track``). A sequence that lacks a modality the chosen tracker reads (a
thermal-only sequence for the TIR-D model) is annotated with the ``fallback`` tracker instead
(the shipped thermal-only ``stark_t_fast`` by default in the CLI).
"""

from __future__ import annotations

import hashlib
import logging
import os
from dataclasses import dataclass
from pathlib import Path

from tirdtrack.core.sequence import Sequence
from tirdtrack.io.dataset import detect_layout, open_path
from tirdtrack.track.base import Tracker
from tirdtrack.track.registry import TrackerSpec, build_tracker

from .render import DisplayConfig, FrameRenderer
from .session import AnnotationSession, SessionConfig, TrackerChoice

__all__ = ["Annotator", "open_annotator", "tracker_identity", "tracker_label"]

log = logging.getLogger(__name__)


def tracker_label(spec: TrackerSpec) -> str:
    """Short name for the page: ``net (tird_fast)``, ``hotblob``."""
    if spec.checkpoint is None:
        return spec.name
    return f"{spec.name} ({Path(spec.checkpoint).stem})"


def tracker_identity(spec: TrackerSpec) -> str:
    """What the run cache is keyed by: name, options, and the weights' content (SHA-256), so a
    replaced model file never serves another model's runs."""
    parts = [spec.name, repr(sorted(dict(spec.options).items()))]
    if spec.checkpoint is not None:
        h = hashlib.sha256()
        with open(spec.checkpoint, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        parts.append(h.hexdigest()[:16])
    return "|".join(parts)


def _fits(tracker: Tracker, seq: Sequence) -> bool:
    return all(seq.has(m) for m in tracker.modalities)


@dataclass
class Annotator:
    """A ready session (not started) and one renderer per sequence."""

    session: AnnotationSession
    renderers: list[FrameRenderer]


def open_annotator(
    path: str | Path,
    tracker: TrackerSpec,
    fallback: TrackerSpec | None = None,
    cfg: SessionConfig = SessionConfig(),  # noqa: B008 - frozen
    display: DisplayConfig = DisplayConfig(),  # noqa: B008 - frozen
) -> Annotator:
    """Open ``path`` (a dataset folder with ``list.txt`` or one sequence folder) for annotation.

    Raises:
        ValueError: a sequence not in the project's layout (the annotator writes the project's
            ``groundtruth.txt``), a read-only folder, a sequence neither tracker can read, or
            anything :class:`AnnotationSession` refuses.
        FileNotFoundError: a missing model file.
    """
    sequences = open_path(path)
    if not sequences:
        raise ValueError(f"{path}: the dataset lists no sequences")
    for seq in sequences:
        folder = Path(seq.path or "")
        layout = detect_layout(folder)
        if layout != "tirdtrack":
            raise ValueError(
                f"{folder}: a {layout} sequence; the annotator writes the project's format "
                "(meta.json + groundtruth.txt): convert it first (tirdtrack.io.write_sequence)"
            )
        if not os.access(folder, os.W_OK):
            raise ValueError(f"{folder}: not writable; the annotation is saved in the folder")
        if len(seq) == 0:
            raise ValueError(f"{folder}: the sequence has no frames")
    built: dict[int, TrackerChoice] = {}

    def choice(spec: TrackerSpec) -> TrackerChoice:
        if id(spec) not in built:
            built[id(spec)] = TrackerChoice(
                tracker_label(spec), build_tracker(spec), tracker_identity(spec)
            )
        return built[id(spec)]

    choices = []
    for seq in sequences:
        c = choice(tracker)
        if not _fits(c.tracker, seq):
            if fallback is None:
                raise ValueError(
                    f"{seq.path}: has {', '.join(seq.modalities)}, the tracker "
                    f"{c.label} reads {', '.join(c.tracker.modalities)}; give --fallback-model"
                )
            c = choice(fallback)
            if not _fits(c.tracker, seq):
                raise ValueError(
                    f"{seq.path}: has {', '.join(seq.modalities)}; neither tracker reads it "
                    f"({c.label} needs {', '.join(c.tracker.modalities)})"
                )
            log.info(
                "%s: no %s; annotating with %s",
                seq.name,
                "/".join(m for m in choice(tracker).tracker.modalities if not seq.has(m)),
                c.label,
            )
        choices.append(c)
    session = AnnotationSession(sequences, choices, cfg)
    renderers = [FrameRenderer(seq, display) for seq in sequences]
    return Annotator(session, renderers)

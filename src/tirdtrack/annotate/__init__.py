"""tirdtrack.annotate: tracker-assisted annotation in the browser, and fine-tuning on the result.

``tirdtrack annotate DATASET`` serves a local page (``server``) over an
:class:`~tirdtrack.annotate.session.AnnotationSession`: the user sets keyframes, the tracker
propagates them forward and backward (``state``: keyframes → runs → one box per frame), the
session saves ``groundtruth.txt`` and ``keyframes.json`` atomically with a journal of edits
(``store``). ``tirdtrack finetune`` (``finetune``) trains the shipped model further on the
annotated sequences and scores a held-out part before and after. Modules load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY: dict[str, str] = {
    "Keyframe": "state",
    "MergeConfig": "state",
    "MergedTrack": "state",
    "merge": "state",
    "needed_runs": "state",
    "AnnotationSession": "session",
    "SessionConfig": "session",
    "TrackerChoice": "session",
    "DisplayConfig": "render",
    "FrameRenderer": "render",
    "make_server": "server",
    "open_annotator": "app",
    "FinetuneConfig": "finetune",
    "run_finetune": "finetune",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tirdtrack.annotate' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value

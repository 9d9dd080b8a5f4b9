"""tirdtrack.eval: pure tracking metrics under a named protocol, and reports.

Never imports ``tirdtrack.models``: any tracker's result files can be scored.
"""

from .metrics import SequenceRun, SequenceScores, TrackerScores, score_sequence, score_tracker
from .protocol import DEFAULT_PROTOCOL, Protocol

__all__ = [
    "DEFAULT_PROTOCOL",
    "Protocol",
    "SequenceRun",
    "SequenceScores",
    "TrackerScores",
    "score_sequence",
    "score_tracker",
]

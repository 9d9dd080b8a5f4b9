"""tirdtrack.eval: pure tracking metrics under a named protocol, and reports.

Never imports ``tirdtrack.models``: any tracker's result files can be scored.
"""

from .metrics import SequenceRun, SequenceScores, TrackerScores, score_sequence, score_tracker
from .protocol import DEFAULT_PROTOCOL, Protocol, protocol_with_overrides
from .report import Report, evaluate_results, write_report

__all__ = [
    "DEFAULT_PROTOCOL",
    "Protocol",
    "Report",
    "SequenceRun",
    "SequenceScores",
    "TrackerScores",
    "evaluate_results",
    "protocol_with_overrides",
    "score_sequence",
    "score_tracker",
    "write_report",
]

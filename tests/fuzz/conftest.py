"""Fuzz-suite reporting: the outcome counts per reader, printed and optionally saved as JSON."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from .harness import COUNTS, EXAMPLES


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if not COUNTS:
        return
    tr = terminalreporter
    total = sum(sum(c.values()) for c in COUNTS.values())
    tr.section(f"fuzz outcomes ({total} inputs, {EXAMPLES} examples per test)")
    for reader in sorted(COUNTS):
        c = COUNTS[reader]
        tr.write_line(
            f"{reader:<28} {sum(c.values()):>6} inputs  {c['accepted']:>6} accepted  "
            f"{c['clean error']:>6} clean errors  {c['crash']:>4} crashes"
        )
    out = os.environ.get("TIRDTRACK_FUZZ_REPORT")
    if out:
        data = {"examples_per_test": EXAMPLES, "readers": {k: dict(v) for k, v in COUNTS.items()}}
        Path(out).write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        tr.write_line(f"fuzz outcomes written to {out}")

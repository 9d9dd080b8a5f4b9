"""Fixtures of the io tests (builders in ``tinyseq.py``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from .tinyseq import tiny_data, tiny_meta


@pytest.fixture
def tiny_sequence(tmp_path: Path) -> Callable[..., Path]:
    """Factory: write a tiny sequence folder (all modalities unless told) and return its path."""
    from tirdtrack.io.sequence_folder import write_sequence

    def make(name: str = "tiny", seed: int = 0, **omit: bool) -> Path:
        d = tiny_data(seed)
        return write_sequence(
            tmp_path / name,
            tiny_meta(name),
            d["gt_xywh"],  # type: ignore[arg-type]
            d["tir"],  # type: ignore[arg-type]
            None if omit.get("no_depth") else d["depth_m"],  # type: ignore[arg-type]
            None if omit.get("no_rgb") else d["rgb"],  # type: ignore[arg-type]
            per_frame=None if omit.get("no_per_frame") else d["per_frame"],  # type: ignore[arg-type]
        )

    return make

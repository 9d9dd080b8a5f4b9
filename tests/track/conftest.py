"""Fixtures of the tracker tests (the world itself is in ``blobworld.py``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from .blobworld import blob_meta, blob_world


@pytest.fixture
def blob_dataset(tmp_path: Path) -> Callable[..., Path]:
    """Factory writing a dataset folder of blob sequences; returns its root."""
    from tirdtrack.io.dataset import write_dataset_list
    from tirdtrack.io.sequence_folder import write_sequence

    def make(n_seq: int = 2, n: int = 20) -> Path:
        root = tmp_path / "dataset"
        names = []
        for k in range(n_seq):
            name = f"walk{k}"
            gone = (12, 15) if k == 1 else None
            gt, tir, depth = blob_world(n, seed=k, gone=gone)
            tags = ("occlusion",) if gone else ("clear",)
            write_sequence(root / name, blob_meta(name, n, tags), gt, tir, depth)
            names.append(name)
        write_dataset_list(root, names)
        return root

    return make

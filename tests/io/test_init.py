"""``tirdtrack.io`` stays light: importing it loads no submodule; names resolve lazily."""

from __future__ import annotations

import subprocess
import sys

import pytest

import tirdtrack.io as tio


def test_import_is_light() -> None:
    code = "import sys, tirdtrack.io; print('cv2' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_lazy_names_resolve_and_unknown_names_fail() -> None:
    from tirdtrack.io.dataset import open_sequence
    from tirdtrack.io.sequence_folder import write_sequence

    assert tio.open_sequence is open_sequence and tio.write_sequence is write_sequence
    assert issubclass(tio.DatasetError, ValueError)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        tio.nope  # noqa: B018

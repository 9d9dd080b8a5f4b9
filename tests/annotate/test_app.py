"""Opening a dataset: the tracker per sequence (thermal-only falls back), refusals."""

from __future__ import annotations

from pathlib import Path

import pytest

from tirdtrack.annotate.app import open_annotator, tracker_identity
from tirdtrack.demo import shipped_model
from tirdtrack.io import write_dataset_list
from tirdtrack.track.registry import TrackerSpec

from .conftest import write_tiny

TIRD = TrackerSpec("net", shipped_model("tird_fast"))
STARK_T = TrackerSpec("net", shipped_model("stark_t_fast"))


@pytest.mark.slow
def test_thermal_only_sequences_get_the_thermal_tracker(tmp_path: Path) -> None:
    write_tiny(tmp_path / "with_depth", n=3)
    write_tiny(tmp_path / "tir_only", n=3, depth=False)
    write_dataset_list(tmp_path, ["with_depth", "tir_only"])
    annot = open_annotator(tmp_path, TIRD, STARK_T)
    try:
        labels = [d["tracker"] for d in annot.session.describe()]
        assert labels == ["net (tird_fast)", "net (stark_t_fast)"]
        assert [r.views for r in annot.renderers] == [("tir", "depth"), ("tir",)]
    finally:
        annot.session.close()
    with pytest.raises(ValueError, match=r"tir_only: has tir, the tracker net \(tird_fast\) reads"):
        open_annotator(tmp_path, TIRD, None)


def test_tracker_identity_follows_the_weights(tmp_path: Path) -> None:
    a = tmp_path / "a.safetensors"
    a.write_bytes(b"one")
    first = tracker_identity(TrackerSpec("net", a))
    a.write_bytes(b"two")  # the lead replaced the model under the same name
    assert tracker_identity(TrackerSpec("net", a)) != first
    assert tracker_identity(TrackerSpec("hotblob", None, options={"threshold": "otsu"})) == (
        "hotblob|[('threshold', 'otsu')]"
    )


def test_read_only_and_empty_datasets_are_refused(tmp_path: Path) -> None:
    seq = write_tiny(tmp_path / "ro", n=3)
    seq.chmod(0o555)
    try:
        if not __import__("os").access(seq, __import__("os").W_OK):
            with pytest.raises(ValueError, match="not writable"):
                open_annotator(seq, TrackerSpec("identity"))
    finally:
        seq.chmod(0o755)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "list.txt").write_text("# nothing yet\n")
    with pytest.raises(ValueError, match="lists no sequences"):
        open_annotator(tmp_path / "empty", TrackerSpec("identity"))

"""``tirdtrack eval``: a report from result folders; faulty inputs exit 2 naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.cli.main import EXIT_BAD_INPUT, main
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.io.results import SequenceResult, write_results
from tirdtrack.io.sequence_folder import write_sequence

N = 5


def _sequence(root: Path) -> Path:
    gt = np.array([[2.0 + i, 3.0, 6.0, 8.0] for i in range(N)])
    tir = [np.zeros((16, 20), np.uint8) for _ in range(N)]
    return write_sequence(
        root / "one", SequenceMeta("one", N, 20, 16, tir=TirEncoding(8, "agc")), gt, tir
    )


def test_eval_single_sequence_and_protocol_override(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seq = _sequence(tmp_path)
    gt = np.array([[2.0 + i, 3.0, 6.0, 8.0] for i in range(N)])
    write_results(tmp_path / "mine", "one", SequenceResult(gt, np.ones(N), np.full(N, 0.01)))
    out = tmp_path / "rep"
    args = ["eval", str(tmp_path / "mine"), "--dataset", str(seq), "--out", str(out)]
    # VOT's TraX runner records frame 0 as an empty region: a perfect tracker has Re = 4/5
    assert main(args) == 0
    assert "| mine | 1.000 | 1.000 | 1.000 | 1.000 | 0.800 | 0.889 |" in capsys.readouterr().out
    sets = ["ao_drop_first_frame=false", "fps_mode=mean_inverse", "lt_first_frame=as_result"]
    assert main([*args, *[a for kv in sets for a in ("--set", kv)]]) == 0
    text = (out / "report.md").read_text()
    assert "| mine | 1.000 | 1.000 | 1.000 | 1.000 | 1.000 | 1.000 | 1.000 | 100.0 |" in text
    assert "frame 0 kept" in text
    assert main([*args, "--set", "frame_zero=yes"]) == EXIT_BAD_INPUT
    assert "protocol override 'frame_zero=yes'" in capsys.readouterr().err
    # every protocol field is typed by its annotation (a float given as an int, a tuple as a list)
    sets = ["precision_at_px=15", "sr_thresholds=0.3,0.6"]
    assert main([*args, *[a for kv in sets for a in ("--set", kv)]]) == 0
    text = (out / "report.md").read_text()
    assert "centre error ≤ 15 px" in text and "SR@{0.3, 0.6}" in text
    assert main([*args, "--set", "precision_at_px=far"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "protocol override 'precision_at_px=far': expected a float, got 'far'" in err


def test_eval_malformed_results_name_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seq = _sequence(tmp_path)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "one.txt").write_text("1,1,5,5\n1,1,5,5\n1,1,-5,5\n1,1,5,5\n1,1,5,5\n")
    code = main(["eval", str(bad), "--dataset", str(seq), "--out", str(tmp_path / "r")])
    assert code == EXIT_BAD_INPUT
    assert "one.txt: line 3 (frame 2)" in capsys.readouterr().err
    (bad / "one.txt").write_text("1,1,5,5\n")
    assert main(["eval", str(bad), "--dataset", str(seq), "--out", str(tmp_path / "r")]) == 2
    assert "one.txt: 1 lines for 5 frames" in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "nope"), "--dataset", str(seq), "--out", "x"]) == 2
    assert "results folder not found" in capsys.readouterr().err

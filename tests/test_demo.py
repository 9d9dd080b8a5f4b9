"""``tirdtrack demo`` end to end on the shipped model: simulate, track, score, render."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.cli.main import main
from tirdtrack.demo import run_demo, shipped_model
from tirdtrack.io.results import read_results


def test_models_are_shipped() -> None:
    # The README's main command depends on these files (exported safetensors + config JSON).
    for name in ("tird_fast", "stark_t_fast", "stark_t_fast_phase1"):
        path = shipped_model(name)
        assert path is not None, f"tirdtrack/assets/{name}.safetensors is missing"
        assert path.with_suffix(".json").is_file()
        assert path.stat().st_size < 25 * 2**20


@pytest.mark.slow
def test_demo_end_to_end(tmp_path) -> None:
    res = run_demo(tmp_path / "demo", scenario="crossing", seed=7, n_frames=16)
    assert res.video.is_file() and res.video.stat().st_size > 1000
    assert (res.report_dir / "report.md").is_file()
    for label, folder in res.results.items():
        out = read_results(folder, res.sequence.name, 16)
        b = out.boxes_xywh
        assert np.all(np.isfinite(b)), label
        # boxes stay inside the 256x192 image
        assert np.all(b[:, 0] >= 0) and np.all(b[:, 0] + b[:, 2] <= 256)
        assert np.all(b[:, 1] >= 0) and np.all(b[:, 1] + b[:, 3] <= 192)
    assert "TIR-D" in res.table_markdown and "hotblob" in res.table_markdown


def test_demo_refuses_a_missing_model(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["demo", "--out", str(tmp_path / "d"), "--model", str(tmp_path / "nope.pt")])
    assert code == 2
    assert "nope.pt" in capsys.readouterr().err

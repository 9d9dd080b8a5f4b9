"""``track_sequence(..., init=...)``: starting on a thermal person proposal instead of a box."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.core.boxes import box_iou
from tirdtrack.core.sequence import Sequence
from tirdtrack.track.baselines import IdentityTracker
from tirdtrack.track.runner import track_sequence

from .blobworld import blob_meta, blob_sequence, blob_world


@pytest.mark.parametrize("mode", ["nearest", "center", "largest"])
def test_every_init_mode_starts_on_the_walker_not_the_radiator(mode: str) -> None:
    # the walker: 10 x 24 px at 3 m, centre (20, 34); the radiator: 10 x 10 px at 6 m,
    # centre (85, 55), farther from the image centre (48, 36) and smaller
    seq = blob_sequence(5)
    starts = []
    res = track_sequence(
        IdentityTracker(), seq, init=mode, on_start=lambda i, p: starts.append((i, p))
    )
    assert len(starts) == 1 and starts[0][0] == 0
    assert float(box_iou(res.boxes_xywh[0][None], seq.gt_xywh[0][None])[0]) > 0.8
    if mode == "nearest":
        assert starts[0][1].depth_m == pytest.approx(3.1, abs=0.05)
    np.testing.assert_array_equal(res.boxes_xywh[-1], res.boxes_xywh[0])  # identity holds it


def test_init_waits_for_the_first_frame_with_a_person() -> None:
    gt, tir, depth = blob_world(6, gone=(0, 2))
    # no radiator either in the first two frames: nobody to start on there
    for i in range(2):
        tir[i] = np.full_like(tir[i], 7000)
    seq = Sequence(blob_meta("late", 6), gt, {"tir": tir.__getitem__, "depth": depth.__getitem__})
    starts = []
    res = track_sequence(
        IdentityTracker(), seq, init="largest", on_start=lambda i, p: starts.append(i)
    )
    assert starts == [2]
    assert np.all(res.confidence[:2] == 0) and res.confidence[2] == 1.0


def test_init_with_nobody_in_view_fails_naming_the_sequence() -> None:
    gt, tir, depth = blob_world(3)
    flat = [np.full_like(t, 7000) for t in tir]
    seq = Sequence(blob_meta("empty", 3), gt, {"tir": flat.__getitem__, "depth": depth.__getitem__})
    with pytest.raises(ValueError, match="empty: --init center: no person found"):
        track_sequence(IdentityTracker(), seq, init="center")


def test_cli_track_init_prints_the_chosen_person(blob_dataset, tmp_path: Path, capsys) -> None:
    from tirdtrack.cli.main import main

    data = blob_dataset(n_seq=1, n=6)
    out = tmp_path / "res"
    args = ["track", "--tracker", "identity", "--dataset", str(data), "--out", str(out)]
    assert main([*args, "--no-progress", "--init", "nearest"]) == 0
    text = capsys.readouterr().out
    assert "walk0: --init nearest chose the person at [" in text and "at 3.10 m in frame 0" in text


def test_cli_options_read_a_comma_list_of_numbers_as_a_list() -> None:
    from tirdtrack.cli.options import key_value
    from tirdtrack.config import resolve_track_config

    key, raw = key_value("score_calibration=0,0,0.4,0.9,1,1")
    cfg = resolve_track_config(None, {key: raw}, where="--opt")
    assert cfg.score_calibration == (0.0, 0.0, 0.4, 0.9, 1.0, 1.0)
    assert key_value("threshold=otsu") == ("threshold", "otsu")
    with pytest.raises(ValueError, match="score_calibration"):
        resolve_track_config(None, {"score_calibration": "0,0,1"}, where="--opt")

"""``tirdtrack viz``: GIF and MP4 of thermal | depth with boxes, score and range."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tirdtrack.cli.main import EXIT_BAD_INPUT, main
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.io.results import SequenceResult, write_results
from tirdtrack.io.sequence_folder import write_sequence

N, W, H = 4, 40, 30


def _setup(tmp_path: Path) -> tuple[Path, Path]:
    gt = np.array([[5.0 + i, 6.0, 10.0, 12.0] for i in range(N)])
    gt[2] = np.nan
    tir = [np.full((H, W), 7000 + 10 * i, np.uint16) for i in range(N)]
    depth = [np.full((H, W), 4.0, np.float32) for _ in range(N)]
    meta = SequenceMeta("v", N, W, H, fps=5.0, tir=TirEncoding(16, "raw"))
    seq = write_sequence(tmp_path / "v", meta, gt, tir, depth)
    boxes = np.nan_to_num(gt, nan=3.0)
    res = SequenceResult(boxes, np.linspace(1, 0.2, N), np.full(N, 0.01), np.full(N, 4.0))
    write_results(tmp_path / "mine", "v", res)
    return seq, tmp_path / "mine"


def test_gif_has_both_panels_boxes_and_legend(tmp_path: Path) -> None:
    import imageio.v2 as imageio

    seq, results = _setup(tmp_path)
    out = tmp_path / "v.gif"
    assert main(["viz", "--seq", str(seq), "--results", str(results), "--out", str(out)]) == 0
    frames = imageio.mimread(out)
    assert len(frames) == N
    f0 = np.asarray(frames[0])[..., :3]
    # two panels of 2× the image, plus a legend of 2 lines (ground truth, one tracker)
    assert f0.shape == (2 * H + 36, 2 * 2 * W, 3)
    # the tracker box (orange) is drawn over the ground truth's top-left corner in both panels
    for px in (2 * 5, 2 * W + 2 * 5):
        assert tuple(f0[2 * 6, px]) == pytest.approx((255, 140, 0), abs=40)


def test_mp4_and_named_results(tmp_path: Path) -> None:
    seq, results = _setup(tmp_path)
    out = tmp_path / "v.mp4"
    spec = f"ours={results / 'v.txt'}"
    assert main(["viz", "--seq", str(seq), "--results", spec, "--out", str(out)]) == 0
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == N
    cap.release()


def test_viz_bad_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seq, results = _setup(tmp_path)
    args = ["viz", "--seq", str(seq), "--results", str(results)]
    assert main([*args, "--out", str(tmp_path / "v.avi")]) == EXIT_BAD_INPUT
    assert "must end in .mp4 or .gif" in capsys.readouterr().err
    (results / "v.txt").write_text("1,1,5,5\n")
    assert main([*args, "--out", str(tmp_path / "v.gif")]) == EXIT_BAD_INPUT
    assert "v.txt: 1 lines for 4 frames" in capsys.readouterr().err


def test_rgb_only_sequence_draws_on_rgb(tmp_path: Path) -> None:
    import imageio.v2 as imageio

    gt = np.array([[5.0, 6.0, 10.0, 12.0]] * N)
    rgb = [np.full((H, W, 3), (10, 20, 200), np.uint8) for _ in range(N)]
    seq = write_sequence(tmp_path / "c", SequenceMeta("c", N, W, H, tir=None), gt, None, rgb=rgb)
    write_results(tmp_path / "r", "c", SequenceResult(gt))
    out = tmp_path / "c.gif"
    assert (
        main(["viz", "--seq", str(seq), "--results", str(tmp_path / "r"), "--out", str(out)]) == 0
    )
    f0 = np.asarray(imageio.mimread(out)[0])[..., :3]
    assert f0.shape == (2 * H + 36, 2 * W, 3)  # one panel: no depth
    assert tuple(f0[2 * 20, 2 * 30]) == pytest.approx((10, 20, 200), abs=12)  # RGB kept as RGB

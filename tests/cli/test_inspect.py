"""``tirdtrack inspect``: summaries of sequences and datasets, previews, exit 2 on bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from tirdtrack.core.sequence import SequenceMeta
from tirdtrack.io.dataset import write_dataset_list
from tirdtrack.io.images import read_image
from tirdtrack.io.sequence_folder import write_sequence

N, W, H = 6, 20, 10


def _sequence(root: Path, name: str = "seq") -> Path:
    # Depth: the top half of every frame has a 3 m return → fill ratio exactly 50 %.
    depth = np.zeros((H, W), dtype=np.float32)
    depth[: H // 2] = 3.0
    gt = np.tile([2.0, 1.0, 4.0, 6.0], (N, 1))
    gt[1] = np.nan
    gt[4] = [0.5, 0.5, 8.0, 3.0]
    meta = SequenceMeta(name, N, W, H, fps=30.0, tags=("corridor",))
    tir = [np.full((H, W), 1000 * i, dtype=np.uint16) for i in range(N)]
    return write_sequence(root / name, meta, gt, tir, [depth] * N)


def test_inspect_sequence_summary_and_preview(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seq = _sequence(tmp_path)
    out = tmp_path / "sheet.png"
    assert main(["inspect", str(seq), "--preview", str(out), "--frames", "3"]) == EXIT_OK
    text = capsys.readouterr().out
    for expected in (
        "frames      6",
        "size        20x10",
        "fps         30",
        "modalities  tir, depth  (tir 16-bit raw)",
        "absent      1 frames (16.7 %)",
        "depth fill  50.0 % of pixels (mean of 3 frames)",
        "box size    4x3 .. 8x6 px",
        "tags        corridor",
        "OK",
    ):
        assert expected in text
    assert read_image(out).ndim == 3


def test_inspect_dataset_writes_one_preview_per_sequence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _sequence(tmp_path, "a")
    _sequence(tmp_path, "b")
    write_dataset_list(tmp_path, ["a", "b"])
    assert main(["inspect", str(tmp_path), "--preview", str(tmp_path / "p.png")]) == EXIT_OK
    text = capsys.readouterr().out
    assert "2 sequences, 12 frames, 2 absent" in text
    assert (tmp_path / "p_a.png").is_file() and (tmp_path / "p_b.png").is_file()


def test_inspect_real_rgbt234(shared_data: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["inspect", str(shared_data / "rgbt234_diamond"), "--frames", "2"]) == EXIT_OK
    text = capsys.readouterr().out
    assert "[rgbt234]" in text and "frames      454" in text and "630x460" in text
    assert "depth fill  -" in text


def test_inspect_bad_box_exits_2_naming_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seq = _sequence(tmp_path)
    lines = (seq / "groundtruth.txt").read_text().splitlines()
    lines[3] = "3,4,-1,5"
    (seq / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    assert main(["inspect", str(seq)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "groundtruth.txt: line 4 (frame 3): box 3,4,-1,5" in err


def test_inspect_all_frames_finds_a_truncated_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seq = _sequence(tmp_path)
    f = seq / "depth" / "000003.png"
    f.write_bytes(f.read_bytes()[:40])
    # Sampling frames 0 and 5 for the fill ratio never decodes frame 3.
    assert main(["inspect", str(seq), "--frames", "2"]) == EXIT_OK
    capsys.readouterr()
    assert main(["inspect", str(seq), "--all-frames"]) == EXIT_BAD_INPUT
    assert "depth/000003.png: truncated PNG" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["nowhere"], "nowhere: no such file or folder"),
        (["{tmp}", "--frames", "0"], "--frames must be at least 1"),
        (["{tmp}", "--depth-range", "5", "1"], "MAX_M must exceed MIN_M"),
        (["{tmp}"], "no known layout"),
    ],
)
def test_inspect_bad_arguments_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    argv = ["inspect", *(a.replace("{tmp}", str(tmp_path)) for a in args)]
    if args[0] == "nowhere":
        argv[1] = str(tmp_path / "nowhere")
    assert main(argv) == EXIT_BAD_INPUT
    assert message in capsys.readouterr().err


def test_inspect_got10k_test_split_says_ground_truth_is_first_frame_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tirdtrack.io.images import write_image

    root = tmp_path / "GOT-10k_Test_000001"
    root.mkdir()
    for i in range(3):
        write_image(root / f"{i + 1:08d}.jpg", np.full((H, W, 3), 90, np.uint8))
    (root / "groundtruth.txt").write_text("1,2,3,4\n")
    assert main(["inspect", str(root)]) == EXIT_OK
    text = capsys.readouterr().out
    assert "[got10k]" in text and "modalities  rgb" in text
    assert "ground truth given for the first frame only" in text

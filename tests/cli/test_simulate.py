"""``tirdtrack simulate``: list, one sequence, a suite, raw streams, determinism, bad input."""

from __future__ import annotations

import filecmp
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.cli.main import EXIT_BAD_INPUT, main
from tirdtrack.io.calibration import load_calibration
from tirdtrack.io.dataset import read_dataset_list
from tirdtrack.io.pointcloud import read_npy
from tirdtrack.io.sequence_folder import read_sequence
from tirdtrack.sim.scenarios import SCENARIOS


def test_list_prints_one_line_per_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == list(SCENARIOS)


def _all_files(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def test_sequence_with_raw_streams_is_byte_identical_twice(tmp_path: Path) -> None:
    outs = [tmp_path / run / "seq" for run in ("a", "b")]
    for out in outs:
        args = [
            "simulate",
            "--scenario",
            "occlusion",
            "--seed",
            "7",
            "--frames",
            "4",
            "--out",
            str(out),
            "--raw",
        ]
        assert main(args) == 0
    files = _all_files(outs[0])
    assert files == _all_files(outs[1])
    _, mismatch, errors = filecmp.cmpfiles(outs[0], outs[1], files, shallow=False)
    assert not mismatch and not errors

    seq = read_sequence(outs[0])
    assert len(seq) == 4 and seq.modalities == ("tir", "depth")
    assert seq.load("tir", 0).dtype == np.uint16
    assert "occlusion" in seq.meta.tags and seq.meta.provenance["seed"] == 7
    assert seq.meta.tir.counts_to_c_gain == 0.01
    # the occluder is a second person: its boxes are listed for distractor pairs
    assert set(seq.per_frame) == {"visible_fraction", "visible_px", "target_xyz_cam", "others_xywh"}
    assert seq.per_frame["others_xywh"].shape == (4, 1, 4)
    assert (outs[0] / "depth_true" / "000003.png").is_file()
    first_sweep = sorted((outs[0] / "raw" / "lidar").glob("*.npy"), key=lambda p: int(p.stem))[0]
    cloud = read_npy(first_sweep)
    assert cloud.time_s is not None and 0.0 <= cloud.time_s.min() < cloud.time_s.max() < 0.1
    # A full 360° sweep indoors: nearly every one of 16 × ~1808 firings returns.
    assert 25_000 < len(cloud) < 29_000 and cloud.ring is not None
    calib = load_calibration(outs[0] / "raw" / "calibration.yaml")
    np.testing.assert_allclose(calib.T_cam_lidar.t, seq.meta.T_cam_lidar.t)
    assert len((outs[0] / "raw" / "thermal" / "times.csv").read_text().splitlines()) == 5
    assert (outs[0] / "raw" / "thermal" / "40000000.png").is_file()  # stems are t_ns


def test_raw_streams_convert_back_to_the_same_depth(tmp_path: Path) -> None:
    """simulator → raw log → ``tirdtrack convert`` gives the simulator's own depth maps."""
    seq = tmp_path / "seq"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "walk",
                "--seed",
                "2",
                "--frames",
                "6",
                "--out",
                str(seq),
                "--raw",
            ]
        )
        == 0
    )
    conv = tmp_path / "converted"
    assert (
        main(
            [
                "convert",
                str(seq / "raw"),
                "--calib",
                str(seq / "raw" / "calibration.yaml"),
                "-o",
                str(conv),
            ]
        )
        == 0
    )
    a, b = read_sequence(seq), read_sequence(conv)
    assert len(b) == 6
    for i in range(6):
        np.testing.assert_array_equal(a.load("tir", i), b.load("tir", i))
        np.testing.assert_array_equal(a.load("depth", i), b.load("depth", i))


def test_suite_writes_list_and_balanced_names(tmp_path: Path) -> None:
    out = tmp_path / "val"
    args = [
        "simulate",
        "--suite",
        "val",
        "--seed",
        "1",
        "--sequences",
        "2",
        "--frames",
        "2",
        "--rgb",
        "dark",
        "--out",
    ]
    assert main([*args, str(out)]) == 0
    names = read_dataset_list(out)
    assert len(names) == 2 and all(n.startswith("val_") for n in names)
    assert len({n.split("_", 2)[2] for n in names}) == 2  # two different scenarios
    seq = read_sequence(out / names[0])
    assert seq.modalities == ("tir", "depth", "rgb") and "val" in seq.meta.tags
    assert seq.meta.attributes["rgb_lighting"] == "dark"


def test_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["simulate", "--scenario", "moonwalk", "--out", str(tmp_path / "x")]) == EXIT_BAD_INPUT
    )
    assert "moonwalk" in capsys.readouterr().err
    assert (
        main(["simulate", "--scenario", "walk", "--frames", "0", "--out", str(tmp_path / "y")])
        == EXIT_BAD_INPUT
    )


@pytest.mark.parametrize(
    ("scenario", "seed"),
    [("ego_motion", 3), ("handheld", 0)],  # handheld seed 0: walking, the head rolls and pitches
)
def test_moving_raw_log_converts_with_its_odometry(
    tmp_path: Path, scenario: str, seed: int
) -> None:
    seq = tmp_path / "seq"
    args = ["simulate", "--scenario", scenario, "--seed", str(seed), "--frames", "4"]
    assert main([*args, "--out", str(seq), "--raw"]) == 0
    conv = tmp_path / "converted"
    raw = seq / "raw"
    assert (
        main(
            [
                "convert",
                str(raw),
                "--calib",
                str(raw / "calibration.yaml"),
                "--odometry",
                str(raw / "odometry.txt"),
                "-o",
                str(conv),
            ]
        )
        == 0
    )
    a, b = read_sequence(seq), read_sequence(conv)
    for i in range(4):
        da, db = a.load("depth", i), b.load("depth", i)
        both = (da > 0) & (db > 0)
        # Deskewed by convert's general interpolation of the 5 ms odometry instead of the
        # simulator's exact poses: the same points, millimetre differences; under the hand's
        # tremor a point or two on a depth edge lands in the next pixel (one in 1,000 at most).
        assert both.sum() > 0.97 * max((da > 0).sum(), (db > 0).sum())
        err = np.abs(da[both] - db[both])
        assert float(np.median(err)) <= 0.001
        assert np.count_nonzero(err > 0.003) <= (
            0 if scenario == "ego_motion" else 0.001 * err.size
        )


def _tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_interrupted_suite_resumes_to_the_same_bytes(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    import shutil

    args = ["simulate", "--suite", "test", "--seed", "2", "--sequences", "3", "--frames", "2"]
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    whole = _tree(tmp_path / "whole")
    cut = tmp_path / "cut"
    shutil.copytree(tmp_path / "whole", cut)
    names = read_dataset_list(cut)
    (cut / "list.txt").unlink()
    (cut / names[1] / "meta.json").unlink()  # interrupted before meta.json (written last)
    shutil.rmtree(cut / names[2] / "depth")  # damaged
    keep = (cut / names[0] / "meta.json").stat().st_mtime_ns
    with caplog.at_level("WARNING"):
        assert main([*args, "--out", str(cut)]) == 0
    assert (cut / names[0] / "meta.json").stat().st_mtime_ns == keep  # finished: kept
    assert "no meta.json (an interrupted write); simulating it again" in caplog.text
    assert "damaged" in caplog.text
    assert _tree(cut) == whole
    # a folder written with other settings is never overwritten
    other = ["simulate", "--suite", "test", "--seed", "2", "--sequences", "3", "--frames", "3"]
    assert main([*other, "--out", str(cut)]) == EXIT_BAD_INPUT
    assert _tree(cut) == whole

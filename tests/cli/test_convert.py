"""``tirdtrack convert`` end to end: ROS1 and ROS2 bags written with rosbags → sequence folders."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.cli.main import main
from tirdtrack.convert.synthetic import R_CAM_LIDAR, Cylinder, RoomScene, vlp16_directions
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform
from tirdtrack.io.bags import write_bag
from tirdtrack.io.calibration import Calibration, calibration_to_dict, save_calibration
from tirdtrack.io.pointcloud import PointCloud
from tirdtrack.io.sequence_folder import read_sequence

CAM = PinholeCamera.from_fov(128, 96, 50.0)
T = RigidTransform(R_CAM_LIDAR, [0.0, -0.05, -0.03])
P = 100_000_000
T0 = 1_700_000_000_000_000_000


def _log(n_sweeps: int = 4, n_frames: int = 8):
    """A static room with a person at 4 m; sweeps with per-point firing times (azimuth order)."""
    sc = RoomScene(people=(Cylinder(4.0, 0.2),))
    dirs, ring = vlp16_directions(0.4)
    dist = sc.raycast(np.zeros(3), dirs)
    ok = np.isfinite(dist)
    xyz = (dirs * dist[:, None])[ok].astype(np.float32)
    ring = ring[ok]
    az = np.arctan2(dirs[ok, 1], dirs[ok, 0])  # −π..π
    frac = (az + np.pi) / (2 * np.pi)
    order = np.argsort(frac, kind="stable")
    clouds = []
    for k in range(n_sweeps):
        t_rel = (frac[order] - 1.0) * P * 1e-9  # stamp = end of sweep
        clouds.append(PointCloud(xyz[order], None, ring[order], t_rel, T0 + (k + 1) * P))
    frames = [
        (T0 + 60_000_000 + i * 40_000_000, np.full((96, 128), 3000 + i, np.uint16))
        for i in range(n_frames)
    ]
    return clouds, frames


@pytest.fixture()
def calib_file(tmp_path: Path) -> Path:
    return save_calibration(tmp_path / "calib.yaml", Calibration(CAM, T, 0))


@pytest.mark.parametrize(("ver", "storage"), [(1, "sqlite3"), (2, "sqlite3"), (2, "mcap")])
def test_bag_to_sequence(tmp_path: Path, calib_file: Path, ver: int, storage: str) -> None:
    clouds, frames = _log()
    bag = write_bag(
        tmp_path / ("log.bag" if ver == 1 else "log2"),
        clouds,
        frames,
        ros_version=ver,
        storage=storage,
    )
    out = tmp_path / "seq"
    rc = main(
        [
            "convert",
            str(bag),
            "--calib",
            str(calib_file),
            "-o",
            str(out),
            "--first-box",
            "50,20,12,40",
        ]
    )
    assert rc == 0
    seq = read_sequence(out)
    assert seq.meta.n_frames == 8 and (seq.meta.width, seq.meta.height) == (128, 96)
    assert seq.meta.fps == pytest.approx(25.0)
    np.testing.assert_array_equal(seq.gt_xywh[0], [50, 20, 12, 40])
    assert np.isnan(seq.gt_xywh[1:]).all()
    fr = seq.frame(3)
    assert fr.tir.dtype == np.uint16 and int(fr.tir[0, 0]) == 3003
    d = fr.depth_m
    assert 0.05 < (d > 0).mean() < 0.2  # 16 scanlines in 96 rows, ~1 point per column
    # The person at x = 4 m (front surface 3.78 m) is in the depth map.
    assert np.any(np.abs(d[d > 0] - 3.78) < 0.05)
    meta = json.loads((out / "meta.json").read_text())
    text = json.dumps(meta)
    assert "sync" in text and "clock_offset_ns" in text
    err = seq.per_frame["sync_error_ns"]
    # In-view points are fired within one rotation of every frame (and much closer on average).
    assert np.all(np.abs(err[np.isfinite(err)]) <= P / 2)
    assert main(["inspect", str(out)]) == 0


@pytest.mark.parametrize("mode", ["completed", "guided"])
def test_boxes_file_and_completed_depth(tmp_path: Path, calib_file: Path, mode: str) -> None:
    clouds, frames = _log()
    bag = write_bag(tmp_path / "log.bag", clouds, frames)
    boxes = tmp_path / "boxes.txt"
    boxes.write_text("\n".join(f"{40 + i},20,12,40" for i in range(8)) + "\n")
    out = tmp_path / "seq"
    assert (
        main(
            [
                "convert",
                str(bag),
                "--calib",
                str(calib_file),
                "-o",
                str(out),
                "--boxes",
                str(boxes),
                "--depth",
                "completed",
            ]
        )
        == 0
    )
    seq = read_sequence(out)
    assert seq.gt_xywh[7, 0] == 47
    assert seq.meta.depth_kind == "completed"
    assert (seq.frame(2).depth_m > 0).mean() > 0.95


def test_bad_inputs_exit_2_naming_the_file(tmp_path: Path, calib_file: Path, capsys) -> None:
    clouds, frames = _log()
    bag = write_bag(tmp_path / "lidar_only.bag", clouds, [])
    assert main(["convert", str(bag), "--calib", str(calib_file), "-o", str(tmp_path / "a")]) == 2
    assert "lidar_only.bag" in capsys.readouterr().err
    full = write_bag(tmp_path / "log.bag", clouds, frames)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 3])
    assert main(["convert", str(cut), "--calib", str(calib_file), "-o", str(tmp_path / "b")]) == 2
    assert "cut.bag" in capsys.readouterr().err
    d = calibration_to_dict(Calibration(CAM, T, 0))
    d["T_cam_lidar"]["R"] = (np.array(d["T_cam_lidar"]["R"]) * 1.05).tolist()
    import yaml

    bad = tmp_path / "bad_calib.yaml"
    bad.write_text(yaml.safe_dump(d))
    assert main(["convert", str(full), "--calib", str(bad), "-o", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "bad_calib.yaml" in err and "orthonormal" in err
    assert (
        main(
            [
                "convert",
                str(full),
                "--calib",
                str(calib_file),
                "-o",
                str(tmp_path / "d"),
                "--image-topic",
                "/nope",
            ]
        )
        == 2
    )
    assert "/nope" in capsys.readouterr().err


def test_folder_input(tmp_path: Path, calib_file: Path) -> None:
    import cv2

    clouds, frames = _log(n_frames=3)
    log_dir = tmp_path / "log"
    (log_dir / "thermal").mkdir(parents=True)
    (log_dir / "lidar").mkdir()
    for t, img in frames:
        cv2.imwrite(str(log_dir / "thermal" / f"{t}.png"), img)
    for c in clouds:
        np.save(log_dir / "lidar" / f"{c.stamp_ns}.npy", c.xyz)
    out = tmp_path / "seq"
    assert main(["convert", str(log_dir), "--calib", str(calib_file), "-o", str(out)]) == 0
    seq = read_sequence(out)
    assert seq.meta.n_frames == 3
    # .npy clouds carry no per-point times: the nearest sweep by stamp is used, and said so.
    assert json.loads((out / "meta.json").read_text())["extra"]["sync"]["per_point_times"] is False


def test_odometry_deskews(tmp_path: Path, calib_file: Path) -> None:
    clouds, frames = _log()
    bag = write_bag(tmp_path / "log.bag", clouds, frames)
    odom = tmp_path / "odom.txt"
    odom.write_text(f"{T0} 0 0 0 0 0 0 1\n{T0 + 10**9} 0.5 0 0 0 0 0 1\n")
    out = tmp_path / "seq"
    rc = main(
        ["convert", str(bag), "--calib", str(calib_file), "-o", str(out), "--odometry", str(odom)]
    )
    assert rc == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["extra"]["depth"]["deskewed"] is True

"""``tirdtrack depth``: the real KITTI frame and the real VLP-16 capture → depth PNGs."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tirdtrack.cli.main import main
from tirdtrack.convert.depth import DepthOptions, cloud_to_depth
from tirdtrack.convert.synthetic import R_CAM_LIDAR
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.depth import depth_to_raw
from tirdtrack.core.transforms import RigidTransform
from tirdtrack.io.calibration import Calibration, load_calibration, save_calibration
from tirdtrack.io.pointcloud import read_pointcloud


def test_kitti_frame_depth_png(shared_data: Path, tmp_path: Path, capsys) -> None:
    root = shared_data / "kitti_000000"
    out = tmp_path / "d.png"
    prev = tmp_path / "p.png"
    rc = main(
        [
            "depth",
            str(root / "velodyne.bin"),
            "--calib",
            str(root / "calib.txt"),
            "--image-size",
            "1224",
            "370",
            "-o",
            str(out),
            "--no-parallax-filter",
            "--preview",
            str(prev),
        ]
    )
    assert rc == 0
    d = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert d.dtype == np.uint16 and d.shape == (370, 1224)
    # shared/data/README.md: ~20,300 points in view, ~4.5 % fill (20,209 distinct pixels).
    assert abs(int(np.count_nonzero(d)) - 20_209) < 50
    assert np.count_nonzero(d) / d.size == pytest.approx(0.045, abs=0.002)
    assert cv2.imread(str(prev)).shape == (370, 1224, 3)
    assert "% fill" in capsys.readouterr().out
    # the PNG is the one pipeline's depth, stored by the one mm encoder (as convert stores it)
    calib = load_calibration(root / "calib.txt", (1224, 370))
    cloud = read_pointcloud(root / "velodyne.bin")
    made = cloud_to_depth(
        cloud.xyz, calib.camera, calib.T_cam_lidar, DepthOptions(parallax_filter=False)
    )
    np.testing.assert_array_equal(d, depth_to_raw(made.depth_m))


def test_vlp16_pcap_completed(shared_data: Path, tmp_path: Path) -> None:
    cam = PinholeCamera.from_fov(256, 192, 50.0)
    calib = save_calibration(
        tmp_path / "c.yaml", Calibration(cam, RigidTransform(R_CAM_LIDAR, [0, 0, 0]))
    )
    out = tmp_path / "d.png"
    pcap = shared_data / "vlp16" / "velodyne_vlp16.pcap"
    assert main(["depth", str(pcap), "--calib", str(calib), "-o", str(out)]) == 0
    sparse = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert 0.01 < np.count_nonzero(sparse) / sparse.size < 0.12
    assert main(["depth", str(pcap), "--calib", str(calib), "-o", str(out), "--complete"]) == 0
    dense = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert np.count_nonzero(dense) > 5 * np.count_nonzero(sparse)


def test_empty_and_nan_clouds(tmp_path: Path, capsys) -> None:
    cam = PinholeCamera.from_fov(64, 48, 50.0)
    calib = save_calibration(tmp_path / "c.yaml", Calibration(cam, RigidTransform.identity()))
    empty = tmp_path / "empty.bin"
    empty.write_bytes(b"")
    assert main(["depth", str(empty), "--calib", str(calib), "-o", str(tmp_path / "x.png")]) == 2
    assert "empty.bin" in capsys.readouterr().err
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((10, 3), np.nan, np.float32))
    assert main(["depth", str(nan), "--calib", str(calib), "-o", str(tmp_path / "x.png")]) == 2
    assert "nan.npy" in capsys.readouterr().err
    behind = tmp_path / "behind.npy"
    np.save(behind, np.array([[0, 0, -5.0]], np.float32))
    assert main(["depth", str(behind), "--calib", str(calib), "-o", str(tmp_path / "x.png")]) == 2
    assert "none of its 1 points" in capsys.readouterr().err


def test_guided_completion_needs_matching_guide(tmp_path: Path, capsys) -> None:
    cam = PinholeCamera.from_fov(64, 48, 50.0)
    calib = save_calibration(
        tmp_path / "c.yaml", Calibration(cam, RigidTransform(R_CAM_LIDAR, [0, 0, 0]))
    )
    pts = np.array([[5.0, y, z] for y in np.linspace(-2, 2, 60) for z in (-0.5, 0.0, 0.5)])
    cloud = tmp_path / "c.npy"
    np.save(cloud, pts.astype(np.float32))
    guide = tmp_path / "g.png"
    cv2.imwrite(str(guide), np.full((48, 64), 1000, np.uint16))
    out = tmp_path / "d.png"
    args = ["depth", str(cloud), "--calib", str(calib), "-o", str(out), "--complete"]
    assert main([*args, "--guide", str(guide)]) == 0
    d = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert np.median(d[d > 0]) == 5000
    cv2.imwrite(str(guide), np.full((10, 10), 1000, np.uint16))
    assert main([*args, "--guide", str(guide)]) == 2
    assert "g.png" in capsys.readouterr().err

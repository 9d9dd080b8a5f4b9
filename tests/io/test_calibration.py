"""Calibration YAML round trip, validation messages, KITTI calib.txt."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform, rot_z
from tirdtrack.io.calibration import (
    Calibration,
    calibration_to_dict,
    load_calibration,
    read_kitti_calib,
    save_calibration,
)

R_CAM_LIDAR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def _calib() -> Calibration:
    cam = PinholeCamera(274.5, 275.0, 127.2, 95.8, 256, 192, (-0.2, 0.05, 0.001, 0.0, 0.0))
    return Calibration(cam, RigidTransform(R_CAM_LIDAR @ rot_z(0.03), [0.01, -0.08, -0.05]), 12_345)


def test_yaml_round_trip(tmp_path: Path) -> None:
    c = _calib()
    p = save_calibration(tmp_path / "calib.yaml", c)
    back = load_calibration(p)
    assert back.camera == c.camera
    np.testing.assert_allclose(back.T_cam_lidar.R, c.T_cam_lidar.R, atol=1e-12)
    np.testing.assert_allclose(back.T_cam_lidar.t, c.T_cam_lidar.t)
    assert back.clock_offset_ns == 12_345


def _write(tmp_path: Path, d: dict) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_fx_fy_form_and_matrix_form(tmp_path: Path) -> None:
    d = {
        "camera": {"width": 256, "height": 192, "fx": 200, "fy": 201, "cx": 128, "cy": 96},
        "T_cam_lidar": {"matrix": np.vstack([np.hstack([R_CAM_LIDAR, [[1], [2], [3]]])]).tolist()},
    }
    c = load_calibration(_write(tmp_path, d))
    assert (c.camera.fx, c.camera.fy, c.camera.cx, c.camera.cy) == (200, 201, 128, 96)
    np.testing.assert_allclose(c.T_cam_lidar.t, [1, 2, 3])
    assert c.clock_offset_ns == 0


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (
            lambda d: d["T_cam_lidar"].__setitem__("R", (np.array(R_CAM_LIDAR) * 1.1).tolist()),
            "not orthonormal",
        ),
        (
            lambda d: d["T_cam_lidar"].__setitem__("R", (-np.array(R_CAM_LIDAR)).tolist()),
            "reflection",
        ),
        (lambda d: d["camera"]["K"][0].__setitem__(0, -5.0), "focal lengths must be positive"),
        (lambda d: d["camera"]["K"][0].__setitem__(2, 400.0), "principal point"),
        (lambda d: d["camera"].pop("width"), "missing 'width'"),
        (lambda d: d.__setitem__("clock_ofset_ns", 5), "unknown keys"),
        (lambda d: d.__setitem__("clock_offset_ns", 0.5), "integer"),
        (lambda d: d["camera"].__setitem__("dist", [0.1, 0.2]), "camera.dist"),
    ],
)
def test_validation_names_file_and_fault(tmp_path: Path, mutate, match: str) -> None:
    d = calibration_to_dict(_calib())
    mutate(d)
    p = _write(tmp_path, d)
    with pytest.raises(ValueError, match=match) as err:
        load_calibration(p)
    assert str(p) in str(err.value)


def test_missing_file() -> None:
    with pytest.raises(FileNotFoundError, match=r"nope.yaml"):
        load_calibration("nope.yaml")


def test_kitti_calib_matches_raw_projection(shared_data: Path) -> None:
    path = shared_data / "kitti_000000" / "calib.txt"
    c = read_kitti_calib(path, 1224, 370)
    vals = {}
    for line in path.read_text().splitlines():
        if ":" in line:
            k, _, v = line.partition(":")
            vals[k.strip()] = np.array(v.split(), dtype=float)
    P2 = vals["P2"].reshape(3, 4)
    R0 = np.eye(4)
    R0[:3, :3] = vals["R0_rect"].reshape(3, 3)
    Tr = np.eye(4)
    Tr[:3] = vals["Tr_velo_to_cam"].reshape(3, 4)
    X = np.array([[8.0, 1.0, -0.5, 1.0], [20.0, -3.0, 1.0, 1.0], [5.0, 0.5, 0.0, 1.0]])
    uvw = (P2 @ R0 @ Tr @ X.T).T
    uv_ref = uvw[:, :2] / uvw[:, 2:]
    uv, _ = c.camera.project(c.T_cam_lidar.apply(X[:, :3]))
    np.testing.assert_allclose(uv, uv_ref, atol=1e-6)
    assert c.camera.fx == pytest.approx(P2[0, 0])
    # load_calibration detects the KITTI format but needs the image size.
    with pytest.raises(ValueError, match="image size"):
        load_calibration(path)
    assert load_calibration(path, (1224, 370)).camera == c.camera


def test_kitti_missing_key(tmp_path: Path) -> None:
    p = tmp_path / "calib.txt"
    p.write_text("P2: " + " ".join(["1"] * 12) + "\nTr_velo_to_cam: " + " ".join(["0"] * 12) + "\n")
    with pytest.raises(ValueError, match="R0_rect"):
        read_kitti_calib(p, 100, 100)


@pytest.mark.parametrize(
    ("camera", "message"),
    [
        ({"width": "256"}, r"camera\.width must be an integer \(pixels\), got '256'"),
        ({"width": 256.5}, r"camera\.width must be an integer \(pixels\), got 256\.5"),
        ({"width": 100000, "height": 100000}, r"image size 100000x100000 outside the limits"),
        ({"fx": 274.5}, r"give K or fx, fy, cx, cy, not both \(also \['fx'\]\)"),
    ],
)
def test_invalid_camera_values_name_the_file(tmp_path: Path, camera: dict, message: str) -> None:
    p = save_calibration(tmp_path / "c.yaml", _calib())
    d = yaml.safe_load(p.read_text())
    d["camera"].update(camera)
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=rf"c\.yaml: (camera: )?{message}"):
        load_calibration(p)


def test_deep_yaml_bad_utf8_and_infinite_offset_name_the_file(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("camera: " + "[" * 5000 + "]" * 5000)
    with pytest.raises(ValueError, match=r"c\.yaml: YAML nested deeper than 32 levels"):
        load_calibration(p)
    p.write_text("camera: " + "[" * 40 + "]" * 40)
    with pytest.raises(ValueError, match=r"c\.yaml: (YAML )?nested deeper than 32 levels"):
        load_calibration(p)
    p.write_bytes(b"camera: {width: \xff}")
    with pytest.raises(ValueError, match=r"c\.yaml: calibration file is not UTF-8 text"):
        load_calibration(p)
    save_calibration(p, _calib())
    p.write_text(p.read_text().replace("clock_offset_ns: 12345", "clock_offset_ns: .inf"))
    with pytest.raises(ValueError, match=r"c\.yaml: clock_offset_ns must be an integer"):
        load_calibration(p)

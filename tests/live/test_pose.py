"""Target geometry and the camera-to-robot transform options."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.sequence import SequenceMeta
from tirdtrack.live.pose import OPTICAL_TO_BODY, parse_transform, robot_from_camera, target_xyz_cam


def test_target_on_the_optical_axis_is_straight_ahead() -> None:
    cam = PinholeCamera(100.0, 100.0, 49.5, 39.5, 100, 80)
    # box centred on the principal point (pixel centres at i + 0.5 - 0.5)
    xyz = target_xyz_cam(np.array([40.0, 30.0, 20.0, 20.0]), 5.0, cam)
    np.testing.assert_allclose(xyz, [0.0, 0.0, 5.0], atol=1e-12)
    # 100 px right at f = 100: 45 degrees, at range 2: x = z = sqrt(2)
    xyz = target_xyz_cam(np.array([140.0, 30.0, 20.0, 20.0]), 2.0, cam)
    np.testing.assert_allclose(xyz, [math.sqrt(2), 0.0, math.sqrt(2)], atol=1e-12)
    assert np.all(np.isnan(target_xyz_cam(np.array([0.0, 0, 1, 1]), math.nan, cam)))


def test_parse_transform_six_numbers_and_file(tmp_path: Path) -> None:
    T = parse_transform("0.2,0,0.5,0,0,90")  # camera 0.2 m ahead, 0.5 m up, looking left
    # the optical axis (camera z) points along robot +y
    np.testing.assert_allclose(T.R @ [0, 0, 1.0], [0, 1.0, 0], atol=1e-12)
    np.testing.assert_allclose(T.apply(np.zeros((1, 3)))[0], [0.2, 0, 0.5])
    f = tmp_path / "T.yaml"
    f.write_text("T_robot_cam:\n  R: [[0,0,1],[-1,0,0],[0,-1,0]]\n  t: [0.1, 0, 1.2]\n")
    T2 = parse_transform(str(f))
    np.testing.assert_allclose(T2.R, OPTICAL_TO_BODY)
    with pytest.raises(ValueError, match="x,y,z,roll,pitch,yaw"):
        parse_transform("1,2,3")


def test_robot_from_camera_prefers_option_then_meta_then_rig() -> None:
    meta = SequenceMeta(
        "s", 1, 8, 6, provenance={"rig": {"camera_height_m": 0.8, "camera_pitch_deg": 10.0}}
    )
    T, where = robot_from_camera(meta)
    assert where == "rig"
    np.testing.assert_allclose(T.t, [0, 0, 0.8])
    # pitched 10 degrees down: the optical axis points forward and down
    axis = T.R @ [0, 0, 1.0]
    assert axis[2] == pytest.approx(-math.sin(math.radians(10)))
    given = parse_transform("0,0,0,0,0,0")
    assert robot_from_camera(meta, given) == (given, "option")
    _, where = robot_from_camera(SequenceMeta("s", 1, 8, 6))
    assert where == "default"

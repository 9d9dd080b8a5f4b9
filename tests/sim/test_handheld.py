"""The hand-held sensor head: its motion model, the scenario, and sensors that agree under it."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.transforms import rot_x, rot_y, rot_z
from tirdtrack.sim.handheld import Handheld, euler_zyx, gait_factor
from tirdtrack.sim.scenarios import RobotPath, build_scenario
from tirdtrack.sim.simulator import Rig, Simulator


def test_euler_matches_the_product_of_axis_rotations() -> None:
    g = np.random.default_rng(0)
    a = g.uniform(-np.pi, np.pi, (5, 3))
    R = euler_zyx(a[:, 0], a[:, 1], a[:, 2])
    for k in range(5):
        ref = rot_z(a[k, 0]) @ rot_y(a[k, 1]) @ rot_x(a[k, 2])
        np.testing.assert_allclose(R[k], ref, atol=1e-12)


def test_still_hand_is_the_identity_and_standing_has_no_gait() -> None:
    still = Handheld(0.0, 0.0, 0.0, 0.0, bob_m=0.0)
    R, d = still.offsets(np.linspace(0, 3, 7), 0.0)
    np.testing.assert_allclose(R, np.broadcast_to(np.eye(3), R.shape), atol=1e-15)
    np.testing.assert_allclose(d, 0.0, atol=1e-15)
    # Walking, a still hand keeps the stride's roll (0.4°) and sideways sway.
    R, d = still.offsets(np.linspace(0, 3, 301), 1.0)
    roll = np.rad2deg(np.arctan2(R[:, 2, 1], R[:, 2, 2]))
    assert np.abs(roll).max() == pytest.approx(0.4, abs=0.01)
    # Standing (gait 0): the head rotates but does not bob.
    R, d = Handheld().offsets(np.linspace(0, 3, 7), 0.0)
    assert np.all(d == 0.0) and not np.allclose(R, np.eye(3))


def test_motion_stays_within_its_amplitudes_and_is_deterministic() -> None:
    h = Handheld(1.0, 0.5, 0.3, 0.1, bob_m=0.02, seed=4)
    t = np.arange(0, 20, 0.002)
    R, d = h.offsets(t, 1.0)
    np.testing.assert_allclose(
        np.einsum("nij,nkj->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    assert np.allclose(np.linalg.det(R), 1.0)
    yaw = np.rad2deg(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    # Sway weights 0.6 + 0.3 + 0.15 of 1°, tremor 0.7 + 0.4 of 0.1°: at most 1.16°.
    assert 0.5 < np.abs(yaw).max() <= 1.16
    assert np.abs(d[:, 2]).max() <= 0.02 + 1e-12 and np.abs(d[:, 2]).max() > 0.019
    assert np.abs(d[:, 1]).max() <= 0.015 + 1e-12
    np.testing.assert_array_equal(
        h.offsets(t[:50], 1.0)[0], Handheld(1.0, 0.5, 0.3, 0.1, seed=4).offsets(t[:50], 1.0)[0]
    )
    assert not np.allclose(Handheld(seed=5).offsets(t[:50])[0], Handheld(seed=4).offsets(t[:50])[0])


def test_tremor_is_in_its_band_and_the_bob_at_the_step_rate() -> None:
    t = np.arange(0, 40, 0.005)
    spectrum_hz = np.fft.rfftfreq(len(t), 0.005)
    R, _ = Handheld(0.0, 0.0, 0.0, tremor_deg=0.1, seed=1).offsets(t)
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    peak = spectrum_hz[np.argmax(np.abs(np.fft.rfft(yaw)))]
    assert 6.0 <= peak <= 12.0
    _, d = Handheld(0.0, 0.0, 0.0, 0.0, bob_m=0.02, step_hz=1.8).offsets(t, 1.0)
    assert spectrum_hz[np.argmax(np.abs(np.fft.rfft(d[:, 2])))] == pytest.approx(1.8, abs=0.03)
    assert spectrum_hz[np.argmax(np.abs(np.fft.rfft(d[:, 1])))] == pytest.approx(0.9, abs=0.03)


def test_gait_follows_the_carriers_speed() -> None:
    path = RobotPath(np.array([[0.0, 0.0, 0.0, 0.0], [2.0, 1.0, 0.0, 0.0], [4.0, 5.0, 0.0, 0.0]]))
    g = gait_factor(lambda t: path.poses(t)[..., :2], np.array([1.0, 3.0, 10.0]))
    np.testing.assert_allclose(g, [0.5, 1.0, 0.0], atol=1e-9)  # 0.5 m/s, 2 m/s (clipped), still


def test_bad_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="angles"):
        Handheld(tremor_deg=20.0)
    with pytest.raises(ValueError, match="step_hz"):
        Handheld(step_hz=0.0)
    with pytest.raises(ValueError, match="bob_m"):
        Handheld(bob_m=float("nan"))


def test_scenario_holds_the_camera_in_the_hand_standing_or_walking() -> None:
    specs = [build_scenario("handheld", s, 6.0) for s in range(6)]
    assert {s.params["walking"] for s in specs} == {True, False}
    for s in specs:
        assert "handheld" in s.tags and s.camera["handheld"]
        assert 1.2 <= s.params["camera_height_m"] <= 1.7
        assert s.robot.is_static != s.params["walking"]
        rig = Rig().for_scenario(s.camera)
        assert rig.handheld == Handheld(**s.camera["handheld"])
        assert rig.to_dict()["handheld"]["seed"] == s.camera["handheld"]["seed"]
    assert "handheld" not in Rig().to_dict()  # a mounted rig's record is unchanged


def test_standing_carrier_still_moves_the_view() -> None:
    spec = next(
        s for s in (build_scenario("handheld", k, 4.0) for k in range(20)) if s.robot.is_static
    )
    sim = Simulator(spec, seed=1)
    T0, T1 = sim.T_world_cam(0.0), sim.T_world_cam(0.5)
    angle = np.rad2deg(np.arccos(np.clip((np.trace(T0.R.T @ T1.R) - 1) / 2, -1, 1)))
    assert 0.01 < angle < 5.0
    # The LiDAR is on the same head: the camera-LiDAR calibration holds at any time.
    R_l, o_l = sim._lidar_frames(np.array([0.5]))
    T_cl = T1.inverse().R @ R_l[0], T1.inverse().apply(o_l)[0]
    np.testing.assert_allclose(T_cl[0], sim.T_cam_lidar.R, atol=1e-12)
    np.testing.assert_allclose(T_cl[1], sim.T_cam_lidar.t, atol=1e-12)
    # No static cache: two frames of a still scene differ where the hand moved the view.
    a, b = sim.thermal_frame(0), sim.thermal_frame(12)
    assert np.count_nonzero(a.ids != b.ids) > 20


def test_lidar_depth_agrees_with_the_true_depth_under_the_hands_motion() -> None:
    spec = next(
        s for s in (build_scenario("handheld", k, 4.0) for k in range(20)) if s.params["walking"]
    )
    errs = {}
    for mode in ("deskewed", "raw"):
        sim = Simulator(spec, seed=2)
        if mode == "raw":
            sim._deskew = lambda xyz, dt_ns, t_ns: xyz
        bad = []
        for f in sim.frames(6, 2):
            m = (f.depth_m > 0) & (f.depth_true_m > 0)
            rel = np.abs(f.depth_m[m] - f.depth_true_m[m]) / f.depth_true_m[m]
            assert m.sum() > 200
            bad.append(np.mean(rel > 0.03))
        errs[mode] = float(np.mean(bad))
    # Range noise (2 cm) and depth edges leave a few per cent; every firing's own pose,
    # deskewed to the frame time, puts the rest where the camera sees it.
    assert errs["deskewed"] < 0.03
    assert errs["deskewed"] < errs["raw"]

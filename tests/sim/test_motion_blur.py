"""The bolometer's lag: streak kernels, trail direction, still scenes untouched."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.motion_blur import MIN_STREAK_PX, apply, streak_kernel


@pytest.mark.parametrize(("dx", "dy"), [(2.0, 0.0), (0.0, -1.5), (1.2, 0.7)])
def test_streak_kernel_is_a_normalised_one_sided_exponential(dx: float, dy: float) -> None:
    k = streak_kernel(dx, dy)
    r = k.shape[0] // 2
    assert k.shape[0] == k.shape[1] and k.sum() == pytest.approx(1.0, abs=1e-6)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    # Every weight lies on the side the motion points to (correlation: the pixel gathers what
    # now lies further along the motion), and the mean offset is about the scale ℓ.
    along = (xx * dx + yy * dy) / np.hypot(dx, dy)
    assert (k[along < -1.0] == 0).all()
    mean = float((k * along).sum())
    assert 0.7 * np.hypot(dx, dy) < mean < 1.1 * np.hypot(dx, dy)


def test_a_moving_dot_leaves_its_trail_behind_and_keeps_its_energy() -> None:
    L = np.zeros((20, 40), np.float32)
    L[10, 20] = 1.0
    out = apply(L, np.zeros(2), [(L > 0, np.array([2.0, 0.0]))], np.zeros_like(L))
    assert out.sum() == pytest.approx(1.0, abs=1e-5)
    assert out[10, 14:20].sum() > 0.3 and out[10, 21:].sum() == pytest.approx(0.0, abs=1e-6)
    # Moving over a background: what it uncovers is the background, not a dark hole.
    bg = np.full_like(L, 0.5)
    L2 = np.where(L > 0, 1.0, bg).astype(np.float32)
    out2 = apply(L2, np.zeros(2), [(L > 0, np.array([2.0, 0.0]))], bg)
    assert out2.min() >= 0.5 - 1e-6 and out2[10, 20] < 1.0
    np.testing.assert_allclose(out2[:, 30:], 0.5)


def test_still_layers_and_a_still_camera_change_nothing() -> None:
    rng = np.random.default_rng(0)
    L = rng.random((24, 32)).astype(np.float32)
    tiny = np.array([MIN_STREAK_PX * 0.9, 0.0])
    out = apply(L, tiny, [(L > 0.5, tiny)], L)
    assert out is L
    turned = apply(L, np.array([3.0, 0.0]), [], L)
    assert not np.allclose(turned, L) and turned.mean() == pytest.approx(L.mean(), abs=0.02)


def test_simulator_lag_streaks_a_walker_and_is_off_at_zero() -> None:
    from dataclasses import replace

    from tirdtrack.sim.people import Person, PersonSpec, Trajectory
    from tirdtrack.sim.scenarios import RobotPath, ScenarioSpec
    from tirdtrack.sim.scene import build_room, finalize
    from tirdtrack.sim.simulator import Rig, Simulator

    rng = np.random.default_rng(0)
    wp = np.array([[0.0, 2.5, -1.5], [2.0, 2.5, 1.5]])  # crossing the view at 1.5 m/s, 2.5 m away
    scene = build_room("classroom", rng, 21.0, wp[:, 1:], clutter=0.0, heat_sources=0.0)
    scene.people = [Person(PersonSpec(), Trajectory(wp))]
    finalize(scene, rng)
    spec = ScenarioSpec("manual", scene, RobotPath.static(), ("manual",))
    rig = Rig(vary_camera=False)
    lagged = Simulator(
        spec, replace(rig, thermal=replace(rig.thermal, time_constant_ms=12.0)), seed=1
    )
    sharp = Simulator(
        spec, replace(rig, thermal=replace(rig.thermal, time_constant_ms=0.0)), seed=1
    )
    a, b = lagged.thermal_frame(25), sharp.thermal_frame(25)
    np.testing.assert_array_equal(a.box_xywh, b.box_xywh)  # the truth is the pixels at t
    d = np.abs(a.tir.astype(int) - b.tir.astype(int)) / 100
    assert d.max() > 1.0  # the silhouette's edges smear by ~2 px
    x, y, w, h = b.box_xywh.astype(int)
    far = np.ones_like(d, bool)
    far[max(y - 15, 0) : y + h + 15, max(x - 20, 0) : x + w + 20] = False
    assert d[far].max() < 0.2  # away from the walker only the optics' scatter tail differs

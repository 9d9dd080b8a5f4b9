"""Fog, rain and smoke: the medium's optics, the LiDAR's link budget, and the scenario."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tirdtrack.sim.raycast import RoomShell
from tirdtrack.sim.scenarios import build_scenario
from tirdtrack.sim.scene import Material, Scene
from tirdtrack.sim.simulator import Simulator
from tirdtrack.sim.weather import Weather, damp_scene


def test_thermal_transmission_by_hand() -> None:
    # V = 39.12 m: β_vis = 3.912 / 39.12 = 0.1 /m; LWIR half of it.
    w = Weather("fog", 39.12, ir_ratio=0.5)
    assert w.beta_vis == pytest.approx(0.1) and w.beta_ir == pytest.approx(0.05)
    L = np.array([10.0, 10.0, 10.0], np.float32)
    out = w.thermal(L, np.array([20.0, 0.0, np.inf], np.float32), 5.0)
    np.testing.assert_allclose(out, [5.0 + 5.0 / np.e, 5.0, 5.0], rtol=1e-6)
    assert not Weather().active and Weather().beta_ir == 0.0


def test_lidar_reach_follows_the_link_budget() -> None:
    rng = np.random.default_rng(0)
    r = np.array([99.0, 101.0, 20.0, 40.0])
    rho = np.array([0.1, 0.1, 0.5, 0.5])
    keep = np.ones(4, bool)
    inten = np.full(4, 50.0)
    # Almost clear air: the VLP-16's 100 m on a 10 % target.
    nearly_clear = Weather("rain", 1e9, backscatter=0.0)
    _, i, k, med = nearly_clear.lidar(r[:2], rho[:2], keep[:2], inten[:2], rng, 0.9)
    assert k.tolist() == [True, False] and not med.any()
    # Fog, V = 50 m (β = 0.078 /m): a person (ρ 0.5) at 20 m is seen, at 40 m not:
    # 0.5 e^{−3.13} / 400 = 5.5e-5 ≥ 1e-5, 0.5 e^{−6.26} / 1600 = 6.0e-7 < 1e-5.
    fog = Weather("fog", 50.0, backscatter=0.0)
    rr, i, k, med = fog.lidar(r[2:], rho[2:], keep[2:], inten[2:], rng, 0.9)
    assert k.tolist() == [True, False]
    assert i[0] == pytest.approx(50.0 * np.exp(-2 * 3.912 / 50.0 * 20.0))
    np.testing.assert_array_equal(rr, r[2:])


def test_droplet_echoes_are_near_and_as_frequent_as_asked() -> None:
    w = Weather("fog", 100.0, backscatter=0.1)  # share 0.1 · 50 / 100 = 0.05
    n = 200_000
    r = np.full(n, np.inf)  # nothing hit (open sky): only the medium can answer
    rr, i, k, med = w.lidar(
        r, np.zeros(n), np.zeros(n, bool), np.zeros(n), np.random.default_rng(1), 0.9
    )
    assert np.array_equal(k, med)
    frac = med.mean()
    # Echo ranges are 0.9 m + Exp(min(1 / 2β, 8 m) = 8 m), kept under 8 m:
    # 0.05 · (1 − e^{−7.1/8}) = 0.0294.
    assert frac == pytest.approx(0.05 * (1 - np.exp(-7.1 / 8.0)), rel=0.05)
    assert rr[med].min() >= 0.9 and rr[med].max() < 8.0 and i[med].max() <= 5.0


def test_bad_weather_is_rejected() -> None:
    with pytest.raises(ValueError, match="kind"):
        Weather("hail", 100.0)
    with pytest.raises(ValueError, match="visibility"):
        Weather("fog")
    with pytest.raises(ValueError, match="ir_ratio"):
        Weather("fog", 100.0, ir_ratio=-1.0)


def test_damping_keeps_heat_sources_and_overcasts_the_sky() -> None:
    mats = (
        Material("wall", 30.0, grad_k_per_m=1.0),
        Material("sky", -20.0, sky=True),
        Material("engine", 60.0, heat_source=True),
        Material("lamp", 40.0, emits_light=True),
        Material("grass", 6.0, fine_k=2.0),
        Material("floor", 10.0),
    )
    scene = Scene("park", 10.0, RoomShell((0, 0, 0), (1, 1, 1)), mats)
    damp_scene(scene, 0.5, 2.0)
    wall, sky, engine, lamp, grass, _ = scene.room_materials
    assert wall.temp_c == 20.0 and wall.grad_k_per_m == 0.5
    assert sky.temp_c == 8.0 and sky.grad_k_per_m == 0.0
    assert engine.temp_c == 60.0 and lamp.temp_c == 40.0
    assert grass.temp_c == 8.0 and grass.fine_k == 1.0
    assert scene.reflected_c == 9.0


def test_weather_scenario_draws_every_kind_in_its_place() -> None:
    specs = [build_scenario("weather", s, 4.0) for s in range(12)]
    kinds = {s.scene.weather.kind for s in specs}
    assert kinds == {"fog", "rain", "smoke"}
    for s in specs:
        w = s.scene.weather
        assert w.kind in s.tags and "weather" in s.tags
        assert ("outdoor" in s.tags) == (w.kind != "smoke")
        assert s.params["weather_kind"] == w.kind
        assert w.visibility_m < (20.1 if w.kind == "smoke" else 3000.1)


def _contrast_and_lidar(spec, frames=(20, 40)):
    sim = Simulator(spec, seed=3)
    out = []
    for f in (sim.frame(i) for i in frames):
        target = f.ids // 100 == 10  # person 0's ids 1000–1099
        near = (f.ids < 1000) & (f.depth_true_m > 0)
        c = np.median(f.temp_c[target]) - np.median(f.temp_c[near])
        out.append((c, f))
    return out


def test_fog_fades_the_target_and_shortens_the_lidar() -> None:
    spec = next(
        s
        for s in (build_scenario("weather", k, 4.0) for k in range(30))
        if s.scene.weather.kind == "fog" and s.scene.weather.visibility_m < 120
    )
    fogged = _contrast_and_lidar(spec)
    clear_spec = replace(spec, scene=replace(spec.scene, weather=Weather()))
    clear = _contrast_and_lidar(clear_spec)
    for (c_fog, f_fog), (c_clear, f_clear) in zip(fogged, clear, strict=True):
        # The same geometry and boxes; the medium only changes what the sensors read.
        np.testing.assert_array_equal(f_fog.box_xywh, f_clear.box_xywh)
        assert abs(c_fog) < abs(c_clear)
        r_fog = np.linalg.norm(f_fog.lidar_xyz, axis=1)
        r_clear = np.linalg.norm(f_clear.lidar_xyz, axis=1)
        assert np.percentile(r_fog, 90) < np.percentile(r_clear, 90)
        assert np.mean(r_fog < 8.0) > np.mean(r_clear < 8.0)  # the droplets' echoes


def test_smoke_veils_the_visible_image_but_not_the_thermal_one() -> None:
    spec = next(
        s
        for s in (build_scenario("weather", k, 2.0) for k in range(30))
        if s.scene.weather.kind == "smoke" and s.scene.weather.visibility_m < 8
    )
    clear_spec = replace(spec, scene=replace(spec.scene, weather=Weather()))
    smoke = Simulator(spec, seed=1, rgb_lighting="lit").frame(5)
    clear = Simulator(clear_spec, seed=1, rgb_lighting="lit").frame(5)
    # Visible: a white-out (V under 8 m); thermal: the smoke's LWIR extinction is a tenth of it.
    assert smoke.rgb.std() < 0.5 * clear.rgb.std()
    assert np.percentile(smoke.temp_c, 95) - np.percentile(smoke.temp_c, 5) > 0.4 * (
        np.percentile(clear.temp_c, 95) - np.percentile(clear.temp_c, 5)
    )

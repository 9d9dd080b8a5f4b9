"""Outdoor scenes, elevated viewpoints, per-sequence camera variation, textures, hands."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.people import PARTS, random_person
from tirdtrack.sim.radiometry import AgcState, tir_encoding
from tirdtrack.sim.scenarios import build_scenario, draw_camera
from tirdtrack.sim.scene import OUTDOOR_KINDS, build_outdoor, value_noise
from tirdtrack.sim.simulator import PERSON_ID0, Rig, Simulator

SMALL = Rig(width=128, height=96)


def test_value_noise_is_bounded_smooth_and_world_anchored() -> None:
    x = np.linspace(0, 3, 301, dtype=np.float32)
    z = np.zeros_like(x)
    n = value_noise(x, z, z, 0.5)
    assert np.all(np.abs(n) <= 1.0) and n.std() > 0.1
    # Lattice points carry their hash, in between it is smooth (small steps).
    assert np.max(np.abs(np.diff(n))) < 0.1
    np.testing.assert_array_equal(n, value_noise(x, z, z, 0.5))


def test_outdoor_sky_is_cold_and_has_no_depth_or_lidar() -> None:
    spec = build_scenario("walk", 0, 1.0)
    assert spec.scene.kind in OUTDOOR_KINDS and "outdoor" in spec.tags
    f = Simulator(spec, SMALL, seed=0).frame(0)
    sky = f.depth_true_m == 0
    assert 0.05 < sky.mean() < 0.8  # robot height, level: the upper part of the image
    temp = tir_encoding().counts_to_c(f.tir)
    assert float(np.median(temp[sky])) < spec.scene.ambient_c - 5.0
    # No LiDAR return from the sky: only edge pixels (the LiDAR sits 10 cm beside the camera).
    assert float((f.depth_m[sky] > 0).mean()) < 0.01
    with pytest.raises(ValueError, match="outdoor kind 'moon'"):
        build_outdoor("moon", np.random.default_rng(0), 10.0, np.zeros((1, 2)))


def test_elevated_view_looks_down_on_small_people() -> None:
    h = []
    for seed in (3, 4, 5):
        spec = build_scenario("elevated", seed, 2.0)
        vp = spec.camera["viewpoint"]
        assert 3.0 <= vp["camera_height_m"] <= 22.0 and vp["camera_pitch_deg"] > 5.0  # mast, drone
        sim = Simulator(spec, SMALL, seed=seed)
        assert sim.rig.camera_height_m == vp["camera_height_m"]
        boxes = [sim.thermal_frame(i).box_xywh for i in range(0, 50, 5)]
        h += [b[3] for b in boxes if np.all(np.isfinite(b))]
    assert h and max(h) < 40  # people 8-35 m away in a 96-px-high image


def test_camera_variation_is_per_sequence_and_can_be_switched_off() -> None:
    a, b = draw_camera(np.random.default_rng(1)), draw_camera(np.random.default_rng(2))
    assert a != b and 0.5 <= a["thermal"]["psf_sigma_px"] <= 2.2
    spec = build_scenario("occlusion", 1, 1.0)
    varied = Simulator(spec, SMALL, seed=1).rig
    assert varied.thermal.netd_k == spec.camera["thermal"]["netd_k"]
    fixed = Simulator(spec, Rig(width=128, height=96, vary_camera=False), seed=1).rig
    assert fixed.thermal == SMALL.thermal and fixed.agc == {}
    assert varied.to_dict()["thermal"]["psf_tail"] == spec.camera["thermal"]["psf_tail"]


def test_detail_enhancement_sharpens_an_edge() -> None:
    img = np.full((20, 40), 29000, np.uint16)
    img[:, 10:20], img[:, 20:30], img[:, 30:] = 29400, 29600, 30000
    plain = AgcState()(img).astype(int)
    dde = AgcState(detail_gain=1.5)(img).astype(int)
    # Overshoot on both sides of the edge (the halo), identical far from it.
    assert dde[10, 19] < plain[10, 19] and dde[10, 20] > plain[10, 20]
    assert 0 < plain[10, 19] < plain[10, 20] < 255
    assert dde[10, 15] == plain[10, 15]


def test_hands_are_skin_unless_gloved_and_clothes_have_texture() -> None:
    warm = random_person(np.random.default_rng(0), 21.0)
    temps = dict(zip(PARTS, warm.part_temps_c(), strict=True))
    assert temps["hand_l"] > temps["torso"] and warm.part_emissivity()[PARTS.index("hand_l")] > 0.97
    spec = build_scenario("occlusion", 4, 1.0)
    f = Simulator(spec, Rig(vary_camera=False), seed=4).thermal_frame(0)
    torso = f.ids == PERSON_ID0 + PARTS.index("torso")
    assert torso.sum() > 50
    # Uniform cloth would vary only by noise (NETD 0.04 K) and the grazing-angle falloff.
    assert float(np.std(f.temp_c[torso])) > 0.15


def test_thermal_frame_is_the_frame_without_lidar() -> None:
    spec = build_scenario("crossing", 2, 1.0)
    a = Simulator(spec, SMALL, seed=2).frame(5)
    b = Simulator(spec, SMALL, seed=2).thermal_frame(5)
    np.testing.assert_array_equal(a.tir, b.tir)
    np.testing.assert_array_equal(a.box_xywh, b.box_xywh)
    assert len(b.lidar_xyz) == 0 and not b.depth_m.any()

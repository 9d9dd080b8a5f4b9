"""The simulator's ground truth, thermal contrast, LiDAR depth and determinism."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.transforms import RigidTransform
from tirdtrack.sim.lidar import LASER_STEP_NS
from tirdtrack.sim.people import N_PARTS, Person, PersonSpec, Trajectory
from tirdtrack.sim.radiometry import tir_encoding
from tirdtrack.sim.raycast import AABB
from tirdtrack.sim.scenarios import SCENARIOS, RobotPath, ScenarioSpec, build_scenario
from tirdtrack.sim.scene import ROOM_KINDS, Material, build_room, finalize
from tirdtrack.sim.simulator import PERSON_ID0, Rig, Simulator

SMALL = Rig(width=128, height=96)


def _target_mask(ids: np.ndarray) -> np.ndarray:
    """The target's body (a carried object is drawn but not part of the box)."""
    return (ids >= PERSON_ID0) & (ids < PERSON_ID0 + N_PARTS)


def _check_box(f) -> None:
    vis = _target_mask(f.ids)
    assert int(vis.sum()) == f.visible_px
    if np.all(np.isfinite(f.box_xywh)):
        x, y, w, h = f.box_xywh.astype(int)
        rows, cols = np.flatnonzero(vis.any(1)), np.flatnonzero(vis.any(0))
        # Tight: the box is exactly the extent of the visible pixels (pixel i covers [i, i+1)).
        assert (x, y, x + w, y + h) == (cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)
        assert f.visible_fraction >= 0.1
    else:
        assert f.visible_px == 0 or f.visible_fraction < 0.1


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_renders(name: str) -> None:
    spec = build_scenario(name, 5, 1.0)
    sim = Simulator(spec, SMALL, seed=5)
    frames = list(sim.frames(3))
    indoor = spec.scene.kind in ROOM_KINDS
    elevated = "elevated" in spec.tags
    for f in frames:
        assert f.tir.shape == (96, 128) and f.tir.dtype == np.uint16
        assert f.agc.dtype == np.uint8
        temp = tir_encoding().counts_to_c(f.tir)
        if indoor:
            assert 5.0 < float(np.median(temp)) < 40.0
            assert 0.05 < float((f.depth_m > 0).mean()) < 0.3  # 4× the 256×192 fill at half size
            assert float((f.depth_true_m > 0).mean()) == 1.0  # a closed room: every ray hits
        else:
            # Outdoors the sky has no depth and no LiDAR return; an elevated camera looks down
            # below the VLP-16's ±15° (few or no points in the image), but sees ground.
            sky = f.depth_true_m == 0
            sky_c = float(np.median(temp[sky])) if sky.any() else None
            if sky_c is not None and spec.scene.weather.active:
                assert abs(sky_c - spec.scene.ambient_c) < 5.0  # fog or low cloud: near the air
            elif sky_c is not None:
                assert sky_c < spec.scene.ambient_c - 2.0
            assert float((f.depth_m > 0).mean()) < 0.3
            if elevated:
                assert float(sky.mean()) < 0.5
            else:
                assert float((f.depth_m > 0).mean()) > 0.0
        _check_box(f)
    assert spec.target is spec.scene.people[0]
    assert name in spec.tags[0] or spec.tags


def _manual_spec(
    path_xy: list[tuple[float, float, float]], extra: list | None = None, ambient: float = 21.0
) -> ScenarioSpec:
    rng = np.random.default_rng(0)
    wp = np.array(path_xy, dtype=float)
    scene = build_room("classroom", rng, ambient, wp[:, 1:], clutter=0.0, heat_sources=0.0)
    scene.objects.extend(extra or [])
    scene.people = [Person(PersonSpec(), Trajectory(wp))]
    finalize(scene, rng)
    return ScenarioSpec("manual", scene, RobotPath.static(), ("manual",))


def test_absent_when_out_of_view_or_fully_occluded() -> None:
    # Walks from straight ahead at 4 m to far to the right (out of the ±25° view).
    spec = _manual_spec([(0.0, 4.0, 0.0), (0.4, 4.0, 0.0), (2.0, 4.0, -3.5)])
    sim = Simulator(spec, SMALL, seed=1)
    first, last = sim.frame(0), sim.frame(49)
    assert np.all(np.isfinite(first.box_xywh)) and first.visible_fraction > 0.95
    assert np.all(np.isnan(last.box_xywh))
    # A wall-sized panel between robot and target: fully hidden although in view.
    panel = (AABB((2.0, -2.0, 0.0), (2.1, 2.0, 2.5)), Material("panel", 21.0))
    spec = _manual_spec([(0.0, 4.0, 0.0), (1.0, 4.0, 0.0)], [panel])
    f = Simulator(spec, SMALL, seed=1).frame(0)
    assert np.all(np.isnan(f.box_xywh))
    assert f.visible_px == 0 and f.alone_px > 200 and f.visible_fraction == 0.0


def test_partial_occlusion_lowers_visible_fraction() -> None:
    desk = (AABB((2.5, -1.0, 0.0), (2.6, 1.0, 0.9)), Material("desk", 21.0))
    spec = _manual_spec([(0.0, 4.0, 0.0), (1.0, 4.0, 0.0)], [desk])
    f = Simulator(spec, SMALL, seed=1).frame(0)
    _check_box(f)
    assert 0.3 < f.visible_fraction < 0.75  # legs and hips behind the desk
    # target_xyz_cam: torso centre ~4 m ahead, camera 1 m up → slightly above the axis (y < 0).
    x, y, z = f.target_xyz_cam
    assert z == pytest.approx(4.0, abs=0.05) and abs(x) < 0.02 and -0.2 < y < 0.0


@pytest.mark.parametrize("name", ["walk", "low_contrast", "heat_clutter"])
def test_target_warmer_than_background_by_scenario_contrast(name: str) -> None:
    checked = 0
    for seed in (11, 12, 13):  # some seeds put the target far away outdoors (few pixels)
        checked += _contrast_checks(name, seed)
    assert checked >= 1


def _contrast_checks(name: str, seed: int) -> int:
    spec = build_scenario(name, seed, 2.0)
    sim = Simulator(spec, Rig(), seed=seed)
    checked = 0
    for i in (0, 20, 40):
        f = sim.thermal_frame(i)
        if not np.all(np.isfinite(f.box_xywh)) or f.visible_px < 150:
            continue
        temp = tir_encoding().counts_to_c(f.tir)
        vis = _target_mask(f.ids)
        x, y, w, h = f.box_xywh.astype(int)
        ring = np.zeros_like(vis)
        ring[max(y - h // 2, 0) : y + h + h // 2, max(x - w, 0) : x + 2 * w] = True
        bg = ring & (f.ids < PERSON_ID0)
        contrast = float(np.median(temp[vis]) - np.median(temp[bg]))
        lo, hi = spec.contrast_k
        assert lo <= contrast <= hi, (name, seed, i, contrast)
        checked += 1
    return checked


def test_sparse_depth_agrees_with_true_depth() -> None:
    spec = build_scenario("occlusion", 2, 1.0)  # always indoors: LiDAR returns everywhere
    f = Simulator(spec, Rig(), seed=2).frame(3)
    m = f.depth_m > 0
    err = np.abs(f.depth_m[m] - f.depth_true_m[m])
    assert m.sum() > 2500
    # Range noise σ = 1.5 cm; the rest are edge pixels the 10 cm parallax leaves.
    assert float(np.median(err)) < 0.02
    assert float(np.mean(err < 0.1)) > 0.95


def test_lidar_points_carry_exact_rings_and_times() -> None:
    spec = build_scenario("walk", 2, 1.0)
    sim = Simulator(spec, SMALL, seed=2)
    pts = sim.lidar_sector(0, sim.fov_sectors[0])
    t0 = sim.rig.lidar.t0_ns
    dt = (pts["t_ns"] - t0) % 55_296
    # Within a firing sequence the laser index is dt / 2.304 µs; its ring follows the table.
    laser = dt // LASER_STEP_NS
    from tirdtrack.sim.lidar import RING_OF_LASER

    assert np.all(dt % LASER_STEP_NS == 0)
    np.testing.assert_array_equal(np.asarray(RING_OF_LASER)[laser], pts["ring"])
    el = np.rad2deg(
        np.arctan2(
            pts["z"] - sim.rig.lidar.ring_z_offsets_m()[pts["ring"]], np.hypot(pts["x"], pts["y"])
        )
    )
    np.testing.assert_allclose(el, pts["ring"] * 2.0 - 15.0, atol=1e-3)


def test_determinism_and_seed_dependence() -> None:
    def run(seed: int):
        return list(Simulator(build_scenario("crossing", 4, 0.5), SMALL, seed=seed).frames(3))

    a, b, c = run(4), run(4), run(5)
    for fa, fb in zip(a, b, strict=True):
        np.testing.assert_array_equal(fa.tir, fb.tir)
        np.testing.assert_array_equal(fa.depth_m, fb.depth_m)
        np.testing.assert_array_equal(fa.box_xywh, fb.box_xywh)
    assert not np.array_equal(a[1].tir, c[1].tir)


def test_ego_motion_moves_the_camera() -> None:
    spec = build_scenario("ego_motion", 3, 4.0)
    assert not spec.robot.is_static
    sim = Simulator(spec, SMALL, seed=3)
    T0, T1 = sim.T_world_cam(0.0), sim.T_world_cam(3.0)
    assert isinstance(T0, RigidTransform)
    assert np.linalg.norm(T1.t - T0.t) > 0.3
    f = sim.frame(75)
    _check_box(f)
    m = f.depth_m > 0
    assert float(np.median(np.abs(f.depth_m[m] - f.depth_true_m[m]))) < 0.05


def test_polished_floor_mirrors_the_person() -> None:
    from dataclasses import replace

    spec = _manual_spec([(0.0, 5.0, 0.0), (1.0, 5.0, 0.0)])
    frames = []
    for specular in (0.0, 0.9):
        mats = list(spec.scene.room_materials)
        mats[4] = replace(mats[4], emissivity=0.9, specular=specular)
        spec.scene.room_materials = tuple(mats)
        spec.scene._tables = None
        frames.append(Simulator(spec, SMALL, seed=1).frame(0))
    matte, shiny = frames
    np.testing.assert_array_equal(matte.box_xywh, shiny.box_xywh)  # truth is unchanged
    x, y, w, h = shiny.box_xywh.astype(int)
    below = (slice(y + h + 1, min(y + h + 8, 96)), slice(x, x + w))
    gain = (shiny.temp_c - matte.temp_c)[below][shiny.ids[below] == 4]
    # 0.1 × 0.9 of the person–room radiance difference: a mirror image ~0.5–1 K warm.
    assert gain.size > 10 and 0.3 < float(gain.max()) < 2.0
    assert float(np.abs(shiny.temp_c - matte.temp_c)[: y + h - 3].max()) < 1e-4


def test_silhouette_edges_are_cooler_than_the_centre() -> None:
    spec = _manual_spec([(0.0, 3.0, 0.0), (1.0, 3.0, 0.0)])
    f = Simulator(spec, Rig(), seed=1).frame(0)
    centre_col = f.box_xywh[0] + f.box_xywh[2] / 2
    for part in (8, 9):  # the thighs: their outer rims are silhouette against the room
        limb = f.ids == PERSON_ID0 + part
        rows = np.flatnonzero(limb.sum(1) > 3)
        diffs = []
        # Along the middle half of the thigh (the clothing texture averages out over rows).
        for r in rows[len(rows) // 4 : 3 * len(rows) // 4]:
            cols = np.flatnonzero(limb[r])
            outer = cols[0] if cols[0] < centre_col else cols[-1]
            middle = cols[len(cols) // 2]
            diffs.append(f.temp_c[r, middle] - f.temp_c[r, outer])
        # Same cloth temperature; the grazing view at the rim emits less.
        assert float(np.mean(diffs)) > 0.3


def test_far_outdoor_returns_stay_storable() -> None:
    """Crossing seed 7 (outdoors) has LiDAR returns up to ~69 m: the depth image drops those
    beyond the dataset's 65 m instead of handing the writer values uint16 mm cannot hold (they
    wrapped to phantom near depths until SIM_VERSION 3), and the raw cloud keeps them."""
    from tirdtrack.core.depth import MAX_STORABLE_RANGE_M, depth_to_raw
    from tirdtrack.sim.scenarios import build_scenario
    from tirdtrack.sim.simulator import Rig, Simulator

    sim = Simulator(build_scenario("crossing", 7, 4 / 25), Rig(), 7, None, agc=False)
    far_raw = 0
    for f in sim.frames(4):
        assert float(f.depth_m.max()) <= MAX_STORABLE_RANGE_M
        depth_to_raw(f.depth_m)  # storable: no exception
        far_raw += int((np.linalg.norm(f.lidar_xyz[:, :3], axis=1) > 66.0).sum())
    assert far_raw > 0  # the scene really has returns the image leaves out


def test_carried_object_is_drawn_but_not_boxed_and_glasses_are_dark() -> None:
    """A box carried in front is drawn near the air's temperature but is not part of the
    target's box (the body is); the lenses of glasses are cooler than the face around them."""
    from dataclasses import replace

    from tirdtrack.sim.people import CARRIED

    spec = _manual_spec([(0.0, 3.0, 0.0), (1.0, 3.0, 0.0001)])
    walker = spec.scene.people[0]
    spec.scene.people = [
        Person(
            replace(walker.spec, carry="box", carry_c=22.0, glasses=True, glasses_c=25.0),
            Trajectory(walker.trajectory.waypoints, initial_yaw=np.pi / 2),
        )
    ]
    f = Simulator(spec, Rig(), seed=1).frame(0)
    box_px = f.ids == PERSON_ID0 + CARRIED
    assert box_px.sum() > 30
    _check_box(f)  # the tight box of the body's pixels
    x, w = f.box_xywh[0], f.box_xywh[2]
    cols = np.flatnonzero(box_px.any(0))
    assert cols[0] < x or cols[-1] + 1 > x + w  # seen from the side, it sticks out of the box
    assert float(np.median(f.temp_c[box_px])) < 25.0  # near the 21 °C air, not the body
    face = f.ids == PERSON_ID0
    assert float(f.temp_c[face].max()) - float(np.percentile(f.temp_c[face], 5)) > 4.0

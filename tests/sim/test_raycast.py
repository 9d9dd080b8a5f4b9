"""Ray–primitive intersections against hand-computed distances, and culling against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.raycast import AABB, Capsule, Ellipsoid, HitBuffer, RayGrid, RoomShell, cast_into


def _ray(o, d):
    o = [np.float32(v) for v in o]
    d = [np.array([v], np.float32) for v in d]
    return (*o, *d)


def test_aabb_front_face_and_miss() -> None:
    box = AABB((2.0, -0.5, -0.5), (3.0, 0.5, 0.5))
    assert box.intersect(*_ray((0, 0, 0), (1, 0, 0)))[0] == pytest.approx(2.0)
    # Not normalised: t is in units of the direction vector (camera rays have z = 1).
    assert box.intersect(*_ray((0, 0, 0), (2, 0, 0)))[0] == pytest.approx(1.0)
    assert np.isinf(box.intersect(*_ray((0, 0, 0), (1, 1, 0)))[0])
    assert np.isinf(box.intersect(*_ray((0, 0, 0), (-1, 0, 0)))[0])


def test_room_shell_faces() -> None:
    room = RoomShell((-1.0, -2.0, 0.0), (5.0, 3.0, 3.0))
    o = (0.0, 0.0, 1.0)
    for d, t_exp, face in [
        ((1, 0, 0), 5.0, 1),
        ((-1, 0, 0), 1.0, 0),
        ((0, -1, 0), 2.0, 2),
        ((0, 1, 0), 3.0, 3),
        ((0, 0, -1), 1.0, 4),
        ((0, 0, 1), 2.0, 5),
    ]:
        t, f = room.intersect_faces(*_ray(o, d))
        assert t[0] == pytest.approx(t_exp)
        assert f[0] == face


def test_capsule_body_and_caps() -> None:
    cap = Capsule((5.0, 0.0, 0.0), (5.0, 0.0, 2.0), 0.5)
    # Side of the cylinder at mid-height: 5 − 0.5.
    assert cap.intersect(*_ray((0, 0, 1), (1, 0, 0)))[0] == pytest.approx(4.5, abs=1e-5)
    # Straight down onto the top cap: sphere of radius 0.5 around z = 2.
    assert cap.intersect(*_ray((5, 0, 10), (0, 0, -1)))[0] == pytest.approx(7.5, abs=1e-5)
    # Below the segment, the bottom sphere: ray at z = −0.3 hits at x = 5 − sqrt(0.25 − 0.09).
    t = cap.intersect(*_ray((0, 0, -0.3), (1, 0, 0)))[0]
    assert t == pytest.approx(5 - np.sqrt(0.16), abs=1e-5)
    assert np.isinf(cap.intersect(*_ray((0, 0, -0.6), (1, 0, 0)))[0])


def test_rotated_ellipsoid() -> None:
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])  # local x → world y
    ell = Ellipsoid((4.0, 0.0, 0.0), R, (1.0, 0.25, 0.5))
    # Along world x the semi-axis is the local y one (0.25).
    assert ell.intersect(*_ray((0, 0, 0), (1, 0, 0)))[0] == pytest.approx(3.75, abs=1e-5)
    lo, hi = ell.bounds()
    np.testing.assert_allclose(lo, [3.75, -1.0, -0.5], atol=1e-9)
    np.testing.assert_allclose(hi, [4.25, 1.0, 0.5], atol=1e-9)


def _pinhole_grid(h: int = 48, w: int = 64, f: float = 40.0) -> RayGrid:
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    # Camera looking along world +x: camera (x right, y down, z fwd) = world (−y, −z, x).
    xn, yn = (u - (w - 1) / 2) / f, (v - (h - 1) / 2) / f
    dx = np.ones_like(xn, np.float32)
    dy, dz = (-xn).astype(np.float32), (-yn).astype(np.float32)
    R_cw = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    return RayGrid(dx, dy, dz, 0.0, 0.0, 0.0, R_cw, np.zeros(3))


def test_culling_matches_brute_force() -> None:
    rng = np.random.default_rng(0)
    grid = _pinhole_grid()
    prims = []
    for i in range(60):
        # Most in front; some beside or behind the camera, straddling its plane.
        c = rng.uniform([1.5, -2, -1.5], [8, 2, 1.5]) if i < 30 else rng.uniform(-3, 3, 3)
        kind = rng.integers(3)
        if kind == 0:
            lo = c - rng.uniform(0.05, 1.5, 3)
            if np.all(lo <= 0) and np.all(c + 0.8 >= 0):
                continue  # the camera may not sit inside a box
            prims.append(AABB(tuple(lo), tuple(c + rng.uniform(0.05, 0.8, 3))))
        elif kind == 1:
            prims.append(Capsule(tuple(c), tuple(c + rng.uniform(-0.6, 0.6, 3)), 0.1))
        else:
            prims.append(Ellipsoid(tuple(c), np.eye(3), tuple(rng.uniform(0.05, 0.4, 3))))
    ids = list(range(len(prims)))
    culled = cast_into(HitBuffer.empty(grid.shape), grid, prims, ids)
    brute = HitBuffer.empty(grid.shape)
    for p, i in zip(prims, ids, strict=True):
        t = p.intersect(grid.ox, grid.oy, grid.oz, grid.dx, grid.dy, grid.dz)
        m = t < brute.t
        brute.t[m], brute.ids[m] = t[m], i
    assert (brute.ids >= 0).sum() > 200
    np.testing.assert_array_equal(culled.ids, brute.ids)
    np.testing.assert_array_equal(culled.t, brute.t)


def test_rect_skips_primitives_outside_the_view() -> None:
    grid = _pinhole_grid()
    assert grid.rect(np.array([5.0, 20.0, 0.0]), np.array([5.5, 21.0, 1.0])) is None
    r0, r1, c0, c1 = grid.rect(np.array([5.0, -0.2, -0.2]), np.array([5.5, 0.2, 0.2]))
    assert 0 < c0 < c1 < 64 and 0 < r0 < r1 < 48


def test_batched_body_matches_per_part_casting() -> None:
    from tirdtrack.sim.people import Person, PersonSpec, Trajectory
    from tirdtrack.sim.raycast import cast_batched

    grid = _pinhole_grid(96, 128, 80.0)
    person = Person(PersonSpec(), Trajectory(np.array([[0.0, 3.0, 0.2], [2.0, 4.0, -0.3]])))
    prims, _ = person.primitives(0.7)
    ids = list(range(100, 100 + len(prims)))
    a = cast_into(HitBuffer.empty(grid.shape), grid, prims, ids)
    b = cast_batched(HitBuffer.empty(grid.shape), grid, prims, ids)
    assert (a.ids >= 0).sum() > 200  # the camera at z = 0 sees the legs and hips
    np.testing.assert_array_equal(a.ids, b.ids)
    np.testing.assert_allclose(a.t, b.t, rtol=1e-5)


@pytest.mark.parametrize("batch_max", [0, 10**9])
def test_cast_body_is_cast_into_bit_for_bit(monkeypatch, batch_max: int) -> None:
    """Both paths of cast_body (all parts at once, and part by part for large bodies) give
    exactly cast_into's buffer, on top of a buffer that already holds something (a wall that
    cuts through the body, so ties and partial cover are exercised)."""
    import tirdtrack.sim.raycast as rc
    from tirdtrack.sim.people import Person, PersonSpec, Trajectory

    monkeypatch.setattr(rc, "BODY_BATCH_MAX_RAYS", batch_max)
    grid = _pinhole_grid(96, 128, 80.0)
    wall = [AABB((3.3, -5.0, -2.0), (3.35, 5.0, 0.1))]
    for t_s in (0.1, 0.7, 1.3):
        person = Person(PersonSpec(), Trajectory(np.array([[0.0, 3.0, 0.2], [2.0, 4.0, -0.3]])))
        prims, _ = person.primitives(t_s)
        ids = list(range(100, 100 + len(prims)))
        start = cast_into(HitBuffer.empty(grid.shape), grid, wall, [7])
        a = cast_into(start.copy(), grid, prims, ids)
        b = rc.cast_body(start.copy(), grid, prims, ids)
        assert (a.ids >= 100).sum() > 100
        np.testing.assert_array_equal(a.ids, b.ids)
        np.testing.assert_array_equal(a.t, b.t)

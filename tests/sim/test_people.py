"""Trajectories, gait, turning and sitting of the articulated walker."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.people import N_PARTS, PARTS, Person, PersonSpec, Trajectory, random_person
from tirdtrack.sim.raycast import Capsule, Ellipsoid


def test_trajectory_interpolates_and_faces_the_way_it_walks() -> None:
    traj = Trajectory(np.array([[0.0, 0.0, 0.0], [2.0, 2.0, 0.0], [4.0, 2.0, 2.0]]))
    p = traj.pose(1.0)
    assert (p.x, p.y) == pytest.approx((1.0, 0.0), abs=1e-6)
    assert p.speed == pytest.approx(1.0, abs=1e-6)
    assert p.yaw == pytest.approx(0.0, abs=1e-3)
    assert traj.pose(3.5).yaw == pytest.approx(np.pi / 2, abs=1e-3)  # walking +y after the turn
    # The gait phase advances with distance walked: 2 m at stride 1.4 m.
    assert traj.pose(2.0).phase == pytest.approx(2 * np.pi * 2.0 / 1.4, rel=5e-3)
    with pytest.raises(ValueError, match="increase"):
        Trajectory(np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))


def _parts(person: Person, t: float) -> dict:
    prims, _ = person.primitives(t)
    assert len(prims) == N_PARTS
    return dict(zip(PARTS, prims, strict=True))


def test_legs_swing_only_when_walking_and_sitting_lowers_the_pelvis() -> None:
    spec = PersonSpec(height_m=1.8)
    walker = Person(spec, Trajectory(np.array([[0.0, 0.0, 0.0], [10.0, 12.0, 0.0]])))
    stander = Person(spec, Trajectory(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])))
    swing = [
        abs(_parts(walker, t)["shin_l"].p1[0] - _parts(walker, t)["shin_r"].p1[0])
        for t in np.linspace(1, 3, 9)
    ]
    assert max(swing) > 0.3  # ankles apart along the walking direction
    still = _parts(stander, 1.0)
    assert abs(still["shin_l"].p1[0] - still["shin_r"].p1[0]) < 1e-6
    head = still["head"]
    assert isinstance(head, Ellipsoid) and 1.55 < head.center[2] + head.semi_axes[2] < 1.85
    sitter = Person(spec, Trajectory(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), ((2.0, 8.0),)))
    standing, seated = _parts(sitter, 1.0)["pelvis"], _parts(sitter, 5.0)["pelvis"]
    assert standing.center[2] > 0.9 and seated.center[2] < 0.6
    thigh = _parts(sitter, 5.0)["thigh_l"]
    assert isinstance(thigh, Capsule) and abs(thigh.p1[2] - thigh.p0[2]) < 0.05  # horizontal


def test_random_people_are_warmer_than_the_room_and_insulation_cools_clothes() -> None:
    rng = np.random.default_rng(0)
    for ambient in (20.0, 30.0):
        for _ in range(20):
            p = random_person(rng, ambient)
            assert p.face_c > p.upper_c > ambient and p.lower_c > ambient
            assert 1.0 <= p.height_m <= 1.98  # children (10 %) to tall adults
    thin = random_person(np.random.default_rng(1), 21.0, insulation=0.0)
    thick = random_person(np.random.default_rng(1), 21.0, insulation=1.0)
    assert thick.upper_c < thin.upper_c

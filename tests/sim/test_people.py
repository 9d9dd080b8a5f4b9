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


def test_carried_objects_sit_where_they_are_carried() -> None:
    """Walking along +x: a backpack behind the torso, a box in front at forearm height, a
    shoulder bag at the hip on its side, a hand bag below the hand; nothing carried, 16 parts."""
    from tirdtrack.sim.people import CARRIED

    traj = Trajectory(np.array([[0.0, 0.0, 0.0], [10.0, 12.0, 0.0]]))
    assert len(Person(PersonSpec(), traj).primitives(1.0)[0]) == N_PARTS
    at = {}
    for kind in ("backpack", "box", "shoulder_bag", "hand_bag"):
        prims, pose = Person(PersonSpec(carry=kind, carry_side=-1), traj).primitives(1.0)
        assert len(prims) == N_PARTS + 1 and CARRIED == N_PARTS
        parts = dict(zip(PARTS, prims, strict=False))
        at[kind] = (np.asarray(prims[CARRIED].center) - [pose.x, pose.y, 0.0], parts)
    torso = np.asarray(at["backpack"][1]["torso"].center) - [traj.pose(1.0).x, 0.0, 0.0]
    assert at["backpack"][0][0] < torso[0] - 0.15 and abs(at["backpack"][0][2] - torso[2]) < 0.2
    assert at["box"][0][0] > torso[0] + 0.3 and 0.9 < at["box"][0][2] < 1.3
    assert at["shoulder_bag"][0][1] < -0.2 and 0.8 < at["shoulder_bag"][0][2] < 1.05  # right
    hand = np.asarray(at["hand_bag"][1]["hand_r"].p1) - [traj.pose(1.0).x, 0.0, 0.0]
    assert at["hand_bag"][0][2] < hand[2] - 0.05 and abs(at["hand_bag"][0][1] - hand[1]) < 0.05
    with pytest.raises(ValueError, match="carry"):
        PersonSpec(carry="umbrella")


def test_bending_tips_the_trunk_forward_and_keeps_the_feet_down() -> None:
    spec = PersonSpec(height_m=1.8)
    wp = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    upright = _parts(Person(spec, Trajectory(wp)), 5.0)
    bent = _parts(Person(spec, Trajectory(wp, bend_intervals=((3.0, 7.0),))), 5.0)
    head_up, head_bent = np.asarray(upright["head"].center), np.asarray(bent["head"].center)
    assert head_bent[2] < head_up[2] - 0.5  # the head comes down ...
    assert head_bent[0] > head_up[0] + 0.4  # ... and forward (facing +x)
    # The torso's long axis now points mostly forward.
    assert abs(np.asarray(bent["torso"].R)[0, 2]) > 0.9
    # The feet stay on the floor: the ankles keep their height within 2 cm.
    for side in ("l", "r"):
        assert bent[f"shin_{side}"].p1[2] == pytest.approx(upright[f"shin_{side}"].p1[2], abs=0.02)
    # The hands hang below the shoulders.
    assert bent["hand_l"].p1[2] < bent["upper_arm_l"].p0[2] - 0.4
    # Outside the interval the pose is exactly the upright one.
    same = _parts(Person(spec, Trajectory(wp, bend_intervals=((3.0, 7.0),))), 1.0)
    assert same["head"].center == _parts(Person(spec, Trajectory(wp)), 1.0)["head"].center


def test_glasses_cover_a_band_at_the_front_of_the_face() -> None:
    spec = PersonSpec(glasses=True)
    person = Person(spec, Trajectory(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])))
    prims, _ = person.primitives(1.0)
    head = prims[0]
    c = np.asarray(head.center)
    ax = np.asarray(head.semi_axes)
    R = np.asarray(head.R)
    eyes = c + R @ (ax * [0.9, 0.0, 0.15])
    nose_tip_low = c + R @ (ax * [0.9, 0.0, -0.3])
    back = c + R @ (ax * [-0.9, 0.0, 0.15])
    got = person.head_is_glasses(np.stack([eyes, nose_tip_low, back]), head)
    assert got.tolist() == [True, False, False]
    bare = Person(PersonSpec(), person.trajectory)
    assert not bare.head_is_glasses(np.stack([eyes]), head).any()


def test_accessories_are_drawn_apart_from_the_scene_generator() -> None:
    """random_person consumes the scenario generator exactly as without accessories (the
    scene of version 3 is kept), and the accessory mix is as designed."""
    from dataclasses import replace

    from tirdtrack.sim.people import with_accessories

    a, b = np.random.default_rng(5), np.random.default_rng(5)
    s = random_person(a, 15.0)
    random_person(b, 15.0)
    assert a.random() == b.random()
    plain = replace(s, glasses=False, carry="")
    assert with_accessories(plain, 15.0) == s  # a function of the person alone
    rng = np.random.default_rng(0)
    people = [random_person(rng, 15.0) for _ in range(2000)]
    carry = np.array([p.carry for p in people])
    assert 0.13 < np.mean(carry == "backpack") < 0.23 and 0.02 < np.mean(carry == "box") < 0.06
    assert 0.25 < np.mean([p.glasses for p in people]) < 0.35
    # Bags sit near the air's temperature, lenses between the air and the face.
    assert all(15.0 < p.carry_c < p.upper_c for p in people[:200])
    assert all(15.0 < p.glasses_c < p.face_c for p in people[:200])

"""Scenarios and suites: balance, seeds, people inside the room and clear of furniture."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from tirdtrack.sim.raycast import AABB
from tirdtrack.sim.scenarios import SCENARIOS, build_scenario, sequence_seed, suite_plan


def test_suite_is_balanced_and_deterministic() -> None:
    n = 2 * len(SCENARIOS)
    plan = suite_plan("train", 3, n)
    assert Counter(s for _, s, _ in plan) == {name: 2 for name in SCENARIOS}
    assert plan == suite_plan("train", 3, n)
    # Another suite seed: other sequence seeds (other scenes), still balanced.
    other = suite_plan("train", 4, n)
    assert not {s for _, _, s in plan} & {s for _, _, s in other}
    assert Counter(s for _, s, _ in other) == {name: 2 for name in SCENARIOS}
    assert all(name.startswith("train_") and name.endswith(scn) for name, scn, _ in plan)


def test_suites_never_share_a_seed() -> None:
    seeds = {s: {sequence_seed(s, 0, i) for i in range(300)} for s in ("train", "val", "test")}
    assert all(len(v) == 300 for v in seeds.values())
    assert not seeds["train"] & seeds["val"]
    assert not seeds["train"] & seeds["test"]
    assert not seeds["val"] & seeds["test"]
    with pytest.raises(ValueError, match="suite"):
        sequence_seed("holdout", 0, 0)


@pytest.mark.parametrize("seed", [22, 49, 358])
def test_side_by_side_fits_a_narrow_corridor(seed: int) -> None:
    # These seeds draw a corridor narrower than twice the pair's gap (they raised before): the
    # pair walks closer, both inside the walls.
    spec = build_scenario("side_by_side", seed, 2.4)
    y_lo, y_hi = spec.scene.room.lo[1], spec.scene.room.hi[1]
    assert 0.0 < spec.params["gap_m"] <= 0.45 * (y_hi - y_lo) + 0.005  # (rounded to cm)
    for person in spec.scene.people[:2]:
        y = person.trajectory.waypoints[:, 2]
        assert np.all((y > y_lo) & (y < y_hi))


def test_unknown_scenario_is_rejected() -> None:
    with pytest.raises(ValueError, match="moonwalk"):
        build_scenario("moonwalk", 0, 1.0)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_people_stay_in_the_room_and_clear_of_furniture(name: str) -> None:
    for seed in (0, 1, 2):
        spec = build_scenario(name, seed, 10.0)
        lo, hi = spec.scene.room.lo, spec.scene.room.hi
        boxes = [
            p
            for p, m in spec.scene.objects
            if isinstance(p, AABB) and m.name != "seat" and p.lo[2] < 1.0 and p.hi[2] > 0.05
        ]  # floor-standing things a walker could run into (not roads painted on the ground)
        for person in spec.scene.people:
            for t in np.arange(0.0, 10.0, 0.1):
                pose = person.trajectory.pose(float(t))
                assert lo[0] + 0.3 < pose.x < hi[0] - 0.3, (name, seed, t)
                assert lo[1] + 0.3 < pose.y < hi[1] - 0.3, (name, seed, t)
                if pose.sit > 0:
                    continue
                for b in boxes:
                    inside = b.lo[0] < pose.x < b.hi[0] and b.lo[1] < pose.y < b.hi[1]
                    assert not inside, (name, seed, t, b)
    assert spec.tags and spec.params["room"] == spec.scene.kind


def test_low_contrast_is_a_warm_room_with_insulated_clothing() -> None:
    spec = build_scenario("low_contrast", 5, 2.0)
    t = spec.target.spec
    assert 29.5 <= spec.scene.ambient_c <= 31.5
    assert t.upper_c - spec.scene.ambient_c < 1.5
    assert spec.contrast_k[1] <= 2.5


def test_some_stops_are_bends_and_are_tagged() -> None:
    """Version 4 turns about half of the sit stops into bends, tagged ``bending``, without a
    seat (nothing to sit on is needed) and without changing the rest of the scene."""
    from tirdtrack.sim.scenarios import build_scenario

    bends = sits = 0
    for seed in range(60):
        spec = build_scenario("walk", seed, 10.0)
        traj = spec.scene.people[0].trajectory
        assert not (traj.sit_intervals and traj.bend_intervals)
        if traj.bend_intervals:
            bends += 1
            assert "bending" in spec.tags
            ((a, b),) = traj.bend_intervals
            assert b - a == pytest.approx(2.5) and traj.pose((a + b) / 2).bend == 1.0
        if traj.sit_intervals:
            sits += 1
            assert "sitting" in spec.tags
    assert bends >= 3 and sits >= 3

"""Named, parameterised, seeded scenarios and the train / val / test suites.

A scenario turns a seed into a :class:`ScenarioSpec`: a furnished room, the target (always
``people[0]``), distractors, the robot's motion, tags for per-attribute evaluation, and the
thermal contrast the target should show. Paths are drawn first and furniture is placed around
them; the occluders of ``occlusion`` are then put deliberately on the line of sight.

Geometry: the robot starts at the origin facing +x; the camera sees about ±25° around +x.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .people import Person, PersonSpec, Trajectory, random_person
from .raycast import AABB
from .scene import (
    OUTDOOR_KINDS,
    ROOM_KINDS,
    Material,
    Scene,
    build_outdoor,
    build_room,
    finalize,
    room_box,
)
from .weather import Weather, damp_scene

__all__ = [
    "SCENARIOS",
    "SUITES",
    "RobotPath",
    "Scenario",
    "ScenarioSpec",
    "build_scenario",
    "draw_camera",
    "sequence_seed",
    "suite_plan",
]

SUITES = ("train", "val", "test")
_SUITE_CODE = {"train": 101, "val": 202, "test": 303}
_HALF_FOV = np.deg2rad(22.0)  # keep planned paths a little inside the camera's ±25°


@dataclass
class RobotPath:
    """Planar robot pose over time: waypoints ``(t_s, x, y, yaw)``, linear in between."""

    waypoints: np.ndarray

    @classmethod
    def static(cls, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> RobotPath:
        return cls(np.array([[0.0, x, y, yaw]]))

    @property
    def is_static(self) -> bool:
        w = np.asarray(self.waypoints)
        return len(w) == 1 or bool(np.all(w[:, 1:] == w[0, 1:]))

    def poses(self, t_s: np.ndarray | float) -> np.ndarray:
        """``(..., 3)`` float64 ``x, y, yaw`` at times ``t_s``."""
        w = np.asarray(self.waypoints, dtype=np.float64)
        t = np.asarray(t_s, dtype=np.float64)
        if len(w) == 1:
            return np.broadcast_to(w[0, 1:], (*t.shape, 3)).copy()
        return np.stack([np.interp(t, w[:, 0], w[:, i]) for i in (1, 2, 3)], axis=-1)


@dataclass
class ScenarioSpec:
    """Everything the renderer needs for one sequence, plus what ``meta.json`` records."""

    name: str
    scene: Scene
    robot: RobotPath
    tags: tuple[str, ...]
    params: dict[str, Any] = field(default_factory=dict)
    #: expected (min, max) of target-minus-background apparent temperature, kelvin
    contrast_k: tuple[float, float] = (1.5, 15.0)
    #: this sequence's camera: ``viewpoint`` (rig fields the scenario's geometry needs, e.g. an
    #: elevated mounting), ``thermal`` (sensor fields: blur, noise, fixed pattern) and ``agc``
    #: (video settings) drawn per sequence; see :func:`draw_camera`
    camera: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def target(self) -> Person:
        return self.scene.people[0]


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    build: Callable[[np.random.Generator, float], ScenarioSpec]


# -- paths --
def _visible_point(
    rng: np.random.Generator, x_lo: float, x_hi: float, y_lo: float, y_hi: float
) -> np.ndarray:
    x = float(rng.uniform(x_lo, x_hi))
    half = x * np.tan(_HALF_FOV)
    return np.array([x, float(rng.uniform(max(-half, y_lo), min(half, y_hi)))])


def _walk_through(
    points: list[np.ndarray],
    speed: float,
    rng: np.random.Generator,
    pause_p: float = 0.2,
    t0: float = 0.0,
) -> np.ndarray:
    """Waypoints ``(t, x, y)`` visiting ``points`` at ``speed`` with occasional pauses."""
    out = [[t0, *points[0]]]
    t = t0
    for p in points[1:]:
        if rng.random() < pause_p:
            t += float(rng.uniform(0.6, 2.0))
            out.append([t, *out[-1][1:]])
        prev = np.asarray(out[-1][1:])
        t += max(float(np.linalg.norm(p - prev)) / (speed * float(rng.uniform(0.85, 1.15))), 0.1)
        out.append([t, *p])
    return np.asarray(out)


def _extend(wp: np.ndarray, t_end: float) -> np.ndarray:
    if wp[-1, 0] < t_end:
        wp = np.vstack([wp, [t_end, *wp[-1, 1:]]])
    return wp


def _wander(
    rng: np.random.Generator,
    duration: float,
    x_lo: float,
    x_hi: float,
    y_lo: float,
    y_hi: float,
    speed: float,
    pause_p: float = 0.2,
) -> np.ndarray:
    pts = [_visible_point(rng, x_lo, x_hi, y_lo, y_hi)]
    wp = np.array([[0.0, *pts[0]]])
    while True:
        pts.append(_visible_point(rng, x_lo, x_hi, y_lo, y_hi))
        wp = _walk_through(pts, speed, rng, pause_p)
        if wp[-1, 0] > duration + 1.0:
            return wp


def _path_samples(wp: np.ndarray, step_m: float = 0.2) -> np.ndarray:
    out = []
    for a, b in zip(wp[:-1, 1:], wp[1:, 1:], strict=True):
        n = max(int(np.linalg.norm(b - a) / step_m), 1)
        out.append(a + (b - a) * np.linspace(0, 1, n + 1)[:, None])
    out.append(wp[-1:, 1:])
    return np.vstack(out)


def _blocks(box: AABB, pts_xy: np.ndarray, clearance: float = 0.35) -> bool:
    """True if floor points ``pts_xy`` come within ``clearance`` of ``box``'s footprint."""
    lo, hi = np.asarray(box.lo) - clearance, np.asarray(box.hi) + clearance
    p = pts_xy
    return bool(
        np.any((p[:, 0] > lo[0]) & (p[:, 0] < hi[0]) & (p[:, 1] > lo[1]) & (p[:, 1] < hi[1]))
    )


# -- assembly --
@dataclass
class _Plan:
    room: _Room
    ambient_c: float
    target: tuple[PersonSpec, Trajectory]
    others: list[tuple[PersonSpec, Trajectory]] = field(default_factory=list)
    robot: RobotPath = field(default_factory=RobotPath.static)
    clutter: float = 0.5
    heat_sources: float = 0.5
    extra: list[tuple[AABB, Material]] = field(default_factory=list)
    viewpoint: dict[str, float] = field(default_factory=dict)
    #: a camera in the hand: :class:`~.handheld.Handheld`'s fields (SIM_VERSION 5)
    handheld: dict[str, float] = field(default_factory=dict)
    #: fog, rain or smoke (SIM_VERSION 6): :class:`~.weather.Weather`'s fields, plus ``damp``
    #: and ``sky_offset_k`` for :func:`~.weather.damp_scene`
    weather: dict[str, Any] = field(default_factory=dict)


def _assemble(
    name: str,
    plan: _Plan,
    rng: np.random.Generator,
    tags: tuple[str, ...],
    params: dict[str, Any],
    contrast_k: tuple[float, float],
) -> ScenarioSpec:
    # Nobody walks through a placed object: drop objects on the target's path, then any
    # bystander whose path runs through what is left.
    target_pts = _path_samples(plan.target[1].waypoints)
    plan.extra = [e for e in plan.extra if not _blocks(e[0], target_pts)]
    plan.others = [
        o
        for o in plan.others
        if not any(_blocks(e[0], _path_samples(o[1].waypoints)) for e in plan.extra)
    ]
    trajs = [plan.target[1]] + [t for _, t in plan.others]
    clear = np.vstack([_path_samples(t.waypoints) for t in trajs] + [plan.robot.waypoints[:, 1:3]])
    if plan.room.outdoor:
        scene = build_outdoor(
            plan.room.kind,
            rng,
            plan.ambient_c,
            clear,
            sun=plan.room.sun,
            clutter=plan.clutter,
            heat_sources=plan.heat_sources,
        )
        tags = (*tags, "outdoor", "night" if plan.room.sun == 0 else "day")
        contrast_k = (-15.0, 35.0)  # a sun-heated road can be warmer than a person
    else:
        scene = build_room(
            plan.room.kind,
            rng,
            plan.ambient_c,
            clear,
            box=plan.room.box,
            clutter=plan.clutter,
            heat_sources=plan.heat_sources,
        )
    scene.objects.extend(plan.extra)
    if plan.weather:
        w = dict(plan.weather)
        damp, sky_offset = w.pop("damp"), w.pop("sky_offset_k")
        scene.weather = Weather(**w)
        damp_scene(scene, damp, sky_offset)
        tags = (*tags, scene.weather.kind)
    # Seated people need something to sit on.
    for _spec, traj in [plan.target, *plan.others]:
        for t0, _ in traj.sit_intervals:
            pose = traj.pose(t0 + 0.5)
            c = np.array([pose.x, pose.y]) - 0.1 * np.array([np.cos(pose.yaw), np.sin(pose.yaw)])
            scene.objects.append(
                (
                    AABB((c[0] - 0.23, c[1] - 0.23, 0.38), (c[0] + 0.23, c[1] + 0.23, 0.43)),
                    Material("seat", plan.ambient_c + 1.0, 0.92, 0.4, 0.1, 0.0, (0.25, 0.2, 0.2)),
                )
            )
    scene.people = [Person(s, t) for s, t in [plan.target, *plan.others]]
    finalize(scene, rng)
    p = {
        "room": plan.room.kind,
        "ambient_c": round(plan.ambient_c, 3),
        "n_people": len(scene.people),
        "target_height_m": round(plan.target[0].height_m, 3),
        **({"sun": round(plan.room.sun, 3)} if plan.room.outdoor else {}),
        **params,
    }
    if scene.room_materials[4].specular > 0:
        tags = (*tags, "floor_reflection")
    # The camera is drawn from its own generator (seeded by the scene's) after everything else.
    camera = draw_camera(np.random.default_rng(int(rng.integers(1 << 62))))
    if plan.viewpoint:
        camera["viewpoint"] = dict(plan.viewpoint)
        p.update({k: round(v, 3) for k, v in plan.viewpoint.items()})
    if plan.weather:
        p.update(
            {
                f"weather_{k}": (round(v, 3) if isinstance(v, float) else v)
                for k, v in plan.weather.items()
            }
        )
    if plan.handheld:
        camera["handheld"] = dict(plan.handheld)
        p.update({f"hand_{k}": round(v, 3) for k, v in plan.handheld.items() if k != "seed"})
    return ScenarioSpec(name, scene, plan.robot, tags, p, contrast_k, camera)


def draw_camera(rng: np.random.Generator) -> dict[str, dict[str, float]]:
    """Per-sequence camera variation: focus, optics scatter, noise, fixed pattern, AGC style.

    Real uncooled cores differ from unit to unit and from setting to setting: a slightly
    defocused lens, more or less residual non-uniformity after the shutter correction, a
    plateau-equalised video with or without digital detail enhancement. Training over the
    spread keeps a model from learning one camera.
    """

    def u(a: float, b: float) -> float:
        return round(float(rng.uniform(a, b)), 4)

    thermal = {
        "psf_sigma_px": u(0.55, 1.4) if rng.random() < 0.6 else u(1.4, 2.2),
        "psf_tail": u(0.02, 0.09),
        "psf_tail_sigma_px": u(3.0, 9.0),
        "netd_k": u(0.03, 0.08),
        "fpn_pixel_k": u(0.02, 0.08),
        "fpn_column_k": u(0.01, 0.06),
        "fpn_shading_k": u(0.0, 0.4),
        "vignetting": u(0.01, 0.06),
    }
    # The bolometer's time constant (SIM_VERSION 4), 7–14 ms: drawn from the values above, not
    # from the scenario's generator, so the rest of the sequence stays version 3's.
    lag = np.random.default_rng([round(v * 1e4) for v in thermal.values()])
    thermal["time_constant_ms"] = round(float(lag.uniform(7.0, 14.0)), 2)
    return {
        "thermal": thermal,
        "agc": {
            "alpha": u(0.1, 0.3),
            "plateau": u(0.005, 0.05),
            "linear_mix": u(0.05, 0.5),
            "detail_gain": u(0.0, 2.0) if rng.random() < 0.8 else 0.0,
            "detail_sigma_px": u(1.0, 2.5),
        },
    }


def _distractor(
    rng: np.random.Generator,
    duration: float,
    ambient: float,
    room: _Room,
    seated_p: float = 0.5,
) -> tuple[PersonSpec, Trajectory]:
    spec = random_person(rng, ambient)
    if rng.random() < seated_p:
        p = _visible_point(rng, 4.0, min(room.x_hi - 0.7, 9.0), room.y_lo, room.y_hi)
        wp = np.array([[0.0, *p], [duration + 2.0, *p]])
        return spec, Trajectory(
            wp, ((-5.0, duration + 5.0),), initial_yaw=float(rng.uniform(-np.pi, np.pi))
        )
    wp = _wander(
        rng,
        duration,
        4.0,
        min(room.x_hi, 10.0),
        room.y_lo,
        room.y_hi,
        float(rng.uniform(0.7, 1.3)),
        0.3,
    )
    return spec, Trajectory(wp)


@dataclass(frozen=True)
class _Room:
    """The room drawn before the paths, so that paths stay inside it (0.6 m from the walls)."""

    kind: str
    box: tuple[tuple[float, float, float], tuple[float, float, float]]
    sun: float = 0.0

    @property
    def outdoor(self) -> bool:
        return self.kind in OUTDOOR_KINDS

    @property
    def y_lo(self) -> float:
        return self.box[0][1] + 0.6

    @property
    def y_hi(self) -> float:
        return self.box[1][1] - 0.6

    @property
    def x_hi(self) -> float:
        return self.box[1][0] - 0.8


def _common(
    rng: np.random.Generator,
    kind: str | None = None,
    length_m: float | None = None,
    outdoor_p: float = 0.6,
) -> tuple[_Room, float]:
    """The room (or outdoor area: its walkable part) and the air temperature.

    Without a ``kind``, an outdoor scene with probability ``outdoor_p`` (day or night, any
    season: −2…32 °C), else one of the rooms (19–24 °C).
    """
    if kind is None and rng.random() < outdoor_p:
        kind = str(rng.choice(OUTDOOR_KINDS))
    if kind in OUTDOOR_KINDS:
        night = rng.random() < 0.3
        sun = 0.0 if night else float(rng.uniform(0.1, 1.0))
        amb = float(rng.uniform(-2.0, 24.0 if night else 32.0))
        length = length_m or float(rng.uniform(18.0, 32.0))
        half = float(rng.uniform(7.0, 12.0))
        return _Room(kind, ((-1.5, -half, 0.0), (length, half, 3.0)), sun), amb
    kind = kind or str(rng.choice(ROOM_KINDS[::2] if rng.random() < 0.7 else ROOM_KINDS))
    return _Room(kind, room_box(kind, rng, length_m)), float(rng.uniform(19.0, 24.0))


def _far(room: _Room, indoor_m: float, wall_m: float = 0.0) -> float:
    """Farthest planned range: ``indoor_m`` in a room; outdoors up to 20 m (small, far people)."""
    if room.outdoor:
        return min(20.0, room.x_hi - wall_m)
    return min(indoor_m, room.x_hi - wall_m)


def _maybe_sit(rng: np.random.Generator, wp: np.ndarray, p: float) -> tuple[np.ndarray, tuple]:
    """With probability ``p``, insert a 2–3.5 s sit at a waypoint in the middle of the path."""
    if rng.random() >= p or len(wp) < 3:
        return wp, ()
    i = int(rng.integers(1, len(wp) - 1))
    stay = float(rng.uniform(2.0, 3.5)) + 2.4
    t_sit = wp[i, 0]
    wp = wp.copy()
    wp[i + 1 :, 0] += stay
    wp = np.insert(wp, i + 1, [t_sit + stay, *wp[i, 1:]], axis=0)
    return wp, ((t_sit, t_sit + stay),)


def _sit_or_bend(sits: tuple) -> tuple[tuple, tuple]:
    """Half of the stops of :func:`_maybe_sit` become a 2.5 s bend (picking something up)
    instead of a sit (SIM_VERSION 4). Decided by a generator seeded by the stop's own time, so
    the scenario's generator, and so the rest of the scene, is the same as in version 3."""
    if not sits:
        return sits, ()
    ((t0, t1),) = sits
    g = np.random.default_rng([round(t0 * 1e6), round(t1 * 1e6)])
    if g.random() < 0.5:
        return sits, ()
    mid = (t0 + t1) / 2
    return (), ((mid - 1.25, mid + 1.25),)


# -- the scenarios --
def _walk(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, amb = _common(rng)
    speed = float(rng.uniform(0.8, 1.5))
    wp, sits = _maybe_sit(
        rng, _wander(rng, duration, 2.5, _far(room, 8.0), room.y_lo, room.y_hi, speed), 0.3
    )
    sits, bends = _sit_or_bend(sits)
    plan = _Plan(
        room,
        amb,
        (random_person(rng, amb), Trajectory(_extend(wp, duration + 1), sits, bends)),
    )
    if rng.random() < 0.6:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "walk",
        plan,
        rng,
        ("walk",) + (("sitting",) if sits else ()) + (("bending",) if bends else ()),
        {"speed_mps": round(speed, 3)},
        (1.5, 15.0),
    )


def _approach_recede(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, amb = _common(rng, length_m=12.5)
    speed = float(rng.uniform(0.9, 1.4))
    far, near = float(rng.uniform(9.0, 10.0)), float(rng.uniform(1.5, 2.0))
    pts = []
    for i in range(int(duration * speed / (far - near)) + 3):
        x = far if i % 2 == 0 else near
        y = float(rng.uniform(-0.25, 0.25)) * x * np.tan(_HALF_FOV)
        pts.append(np.array([x, float(np.clip(y, room.y_lo, room.y_hi))]))
    wp = _walk_through(pts, speed, rng, 0.4)
    plan = _Plan(room, amb, (random_person(rng, amb), Trajectory(_extend(wp, duration + 1))))
    if rng.random() < 0.5:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "approach_recede",
        plan,
        rng,
        ("scale_change",),
        {"near_m": round(near, 2), "far_m": round(far, 2)},
        (1.5, 15.0),
    )


def _turn(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, amb = _common(rng)
    speed = float(rng.uniform(0.7, 1.2))
    cx, r = float(rng.uniform(4.0, _far(room, 6.5, 1.5))), float(rng.uniform(0.8, 1.4))
    cy = (room.y_lo + room.y_hi) / 2 if room.kind == "corridor" else 0.0
    r = min(r, (room.y_hi - room.y_lo) / 2)
    pts = []
    a0 = float(rng.uniform(0, 2 * np.pi))
    direction = 1 if rng.random() < 0.5 else -1
    n = int(duration * speed / (2 * np.pi * r / 10)) + 12
    for i in range(n):
        if i % 14 == 13:  # now and then reverse on the spot: a 180° turn
            direction = -direction
        a0 += direction * 2 * np.pi / 10
        pts.append(np.array([cx + r * np.cos(a0), cy + r * np.sin(a0)]))
    wp, sits = _maybe_sit(rng, _walk_through(pts, speed, rng, 0.15), 0.25)
    sits, bends = _sit_or_bend(sits)
    plan = _Plan(
        room,
        amb,
        (random_person(rng, amb), Trajectory(_extend(wp, duration + 1), sits, bends, turn_s=0.6)),
    )
    if rng.random() < 0.4:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "turn",
        plan,
        rng,
        ("turn", "pose_change") + (("sitting",) if sits else ()) + (("bending",) if bends else ()),
        {"circle_radius_m": round(r, 2)},
        (1.5, 15.0),
    )


def _crossing(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    indoor = "classroom" if rng.random() < 0.5 else "lab"
    room, amb = _common(rng, None if rng.random() < 0.5 else indoor, outdoor_p=1.0)
    target = random_person(rng, amb)
    # The distractor shares the target's heat signature and build, differs slightly in height.
    twin = replace(
        target,
        height_m=target.height_m + float(rng.uniform(-0.06, 0.06)),
        rgb_upper=tuple(float(c) for c in rng.uniform(0.05, 0.8, 3)),
    )
    d1 = float(rng.uniform(3.5, 6.5))
    d2 = d1 + float(rng.choice([-1.0, 1.0])) * float(rng.uniform(1.5, 3.0))
    d2 = float(np.clip(d2, 2.0, min(9.5, room.x_hi)))
    speed = float(rng.uniform(0.8, 1.3))
    wp = _wander(rng, duration, d1 - 0.5, d1 + 0.5, room.y_lo, room.y_hi, speed * 0.8, 0.3)
    # The twin crosses the view laterally, back and forth, timed to pass the target.
    half = d2 * np.tan(np.deg2rad(32)) + 0.5
    s2 = float(rng.uniform(0.9, 1.4))
    pts = [
        np.array([d2, max(-half, room.y_lo) if i % 2 == 0 else min(half, room.y_hi)])
        for i in range(int(duration * s2 / 2 / half) + 3)
    ]
    wp2 = _walk_through(pts, s2, rng, 0.5, t0=-float(rng.uniform(0.0, 2 * half / s2)))
    plan = _Plan(
        room,
        amb,
        (target, Trajectory(_extend(wp, duration + 1))),
        [(twin, Trajectory(_extend(wp2, duration + 1)))],
        clutter=0.3,
    )
    return _assemble(
        "crossing",
        plan,
        rng,
        ("distractor", "similar_object", "occlusion"),
        {"target_range_m": round(d1, 2), "distractor_range_m": round(d2, 2)},
        (1.5, 15.0),
    )


def _heat_clutter(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, amb = _common(rng)
    speed = float(rng.uniform(0.8, 1.3))
    wp = _wander(rng, duration, 3.0, _far(room, 7.5), room.y_lo, room.y_hi, speed)
    plan = _Plan(
        room,
        amb,
        (random_person(rng, amb), Trajectory(_extend(wp, duration + 1))),
        clutter=0.7,
        heat_sources=1.0,
    )
    # Person-sized hot objects near the path: a space heater, a coffee machine, a warm coat rack.
    samples = _path_samples(wp)
    for _ in range(int(rng.integers(3, 6))):
        p = samples[int(rng.integers(len(samples)))]
        x, y = p[0] + float(rng.uniform(0.6, 2.0)), p[1] + float(rng.uniform(-1.0, 1.0))
        w, h = float(rng.uniform(0.3, 0.6)), float(rng.uniform(0.6, 1.7))
        hot = Material(
            "heater", amb + float(rng.uniform(8.0, 35.0)), 0.92, 0.4, 0.5, 0.0, (0.4, 0.4, 0.4)
        )
        plan.extra.append((AABB((x, y - w / 2, 0.0), (x + w, y + w / 2, h)), hot))
    if rng.random() < 0.5:
        plan.others.append(_distractor(rng, duration, amb, room, seated_p=0.8))
    return _assemble(
        "heat_clutter",
        plan,
        rng,
        ("heat_clutter", "background_clutter"),
        {"n_hot_objects": len(plan.extra)},
        (1.5, 15.0),
    )


def _low_contrast(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, _ = _common(rng, outdoor_p=0.0)
    amb = float(rng.uniform(29.5, 31.5))
    speed = float(rng.uniform(0.8, 1.4))
    wp = _wander(rng, duration, 2.5, min(7.5, room.x_hi), room.y_lo, room.y_hi, speed)
    target = random_person(rng, amb, insulation=float(rng.uniform(0.85, 1.0)))
    plan = _Plan(room, amb, (target, Trajectory(_extend(wp, duration + 1))), heat_sources=0.3)
    if rng.random() < 0.5:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "low_contrast",
        plan,
        rng,
        ("low_contrast", "warm_room"),
        {"clothing_upper_c": round(target.upper_c, 2)},
        (0.0, 2.5),
    )


def _occlusion(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, amb = _common(rng, "classroom" if rng.random() < 0.6 else "lab")
    speed = float(rng.uniform(0.8, 1.3))
    depth = float(rng.uniform(4.5, 7.0))
    half = depth * np.tan(_HALF_FOV)
    pts = [
        np.array(
            [
                depth + float(rng.uniform(-0.3, 0.3)),
                float(np.clip(half * (1 if i % 2 else -1), room.y_lo, room.y_hi)),
            ]
        )
        for i in range(int(duration * speed / (2 * half)) + 3)
    ]
    wp = _walk_through(pts, speed, rng, 0.2)
    plan = _Plan(
        room, amb, (random_person(rng, amb), Trajectory(_extend(wp, duration + 1))), clutter=0.4
    )
    wood = Material("desk", amb, 0.9, 0.5, 0.1, 0.0, (0.55, 0.4, 0.25))
    metal = Material("cabinet", amb - 0.5, 0.85, 0.7, 0.1, 0.0, (0.45, 0.47, 0.5))
    # A tall cabinet on the line of sight (brief full occlusion) and a desk (legs hidden).
    # Near the path and narrow, so full occlusion is brief (about a second at walking speed).
    xc = min(depth * float(rng.uniform(0.6, 0.75)), depth - 1.15)
    yc = float(rng.uniform(-0.4, 0.4)) * xc * np.tan(_HALF_FOV)
    wc = float(rng.uniform(0.45, 0.7))
    plan.extra.append(
        (AABB((xc, yc - wc / 2, 0.0), (xc + 0.4, yc + wc / 2, float(rng.uniform(1.9, 2.2)))), metal)
    )
    xd = depth - float(rng.uniform(1.45, 1.8))
    yd = -yc + float(rng.uniform(-0.3, 0.3))
    plan.extra.append((AABB((xd, yd - 0.8, 0.71), (xd + 0.7, yd + 0.8, 0.75)), wood))
    plan.extra.append((AABB((xd, yd - 0.8, 0.05), (xd + 0.03, yd + 0.8, 0.71)), wood))
    if rng.random() < 0.4:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "occlusion",
        plan,
        rng,
        ("occlusion", "partial_occlusion", "full_occlusion"),
        {"cabinet_x_m": round(xc, 2), "desk_x_m": round(xd, 2)},
        (1.5, 15.0),
    )


def _exit_reenter(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    room, amb = _common(rng, "classroom" if rng.random() < 0.6 else "lab")
    speed = float(rng.uniform(0.9, 1.4))
    # Leave towards the wider side of the room, at a range from which that wall is out of view.
    side = 1 if room.y_hi > -room.y_lo else -1
    wall = room.y_hi if side > 0 else -room.y_lo
    depth = float(rng.uniform(2.5, min(6.0, (wall - 0.3) / np.tan(np.deg2rad(30)))))
    out = min(depth * np.tan(np.deg2rad(27)) + 0.5, wall)  # just out of the ±25° view
    pts: list[np.ndarray] = [np.array([depth, 0.0])]
    for _ in range(int(duration / 3) + 3):
        pts.append(np.array([depth + float(rng.uniform(-0.5, 0.5)), side * out]))
        pts.append(pts[-1].copy())  # a pause out of view (duplicated point; see pause below)
        # Back in view for a while before the next exit.
        for _ in range(int(rng.integers(2, 4))):
            pts.append(_visible_point(rng, depth - 0.5, depth + 0.5, room.y_lo, room.y_hi))
    wp = _walk_through(pts, speed, rng, 0.0)
    # Waiting out of view: stretch every out-of-view stop by 0.5–1.5 s.
    for i in range(1, len(wp)):
        if np.allclose(wp[i, 1:], wp[i - 1, 1:]):
            wp[i:, 0] += float(rng.uniform(0.5, 1.5))
    plan = _Plan(room, amb, (random_person(rng, amb), Trajectory(_extend(wp, duration + 1))))
    if rng.random() < 0.5:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "exit_reenter",
        plan,
        rng,
        ("out_of_view", "reappearance"),
        {"range_m": round(depth, 2)},
        (1.5, 15.0),
    )


def _leading_path(
    rng: np.random.Generator, room: _Room, start_xy: np.ndarray, speed: float
) -> np.ndarray:
    """Waypoints of a target leading a follower down the room from ``start_xy``, weaving
    within ±2.5 m, turning round near the far end (60 points, occasional pauses)."""
    pts = [start_xy]
    y_lo, y_hi = max(room.y_lo, -2.5), min(room.y_hi, 2.5)
    while len(pts) < 60:
        nx = pts[-1][0] + float(rng.uniform(1.5, 3.0))
        if nx > room.x_hi - 1.0:
            nx = float(rng.uniform(3.0, 5.0))  # turn round and come back
        pts.append(np.array([nx, float(rng.uniform(y_lo, y_hi))]))
    return _walk_through(pts, speed, rng, 0.15)


def _follow(target: Trajectory, duration: float, keep_m: float, v_max: float) -> RobotPath:
    """A simple person-following controller at 25 Hz: turn to face, drive to keep ``keep_m``."""
    dt = 0.04
    x = y = yaw = 0.0
    v = w = 0.0
    out = []
    for i in range(int(duration / dt) + 3):
        t = i * dt
        p = target.pose(t)
        dx, dy = p.x - x, p.y - y
        err = float(np.arctan2(np.sin(np.arctan2(dy, dx) - yaw), np.cos(np.arctan2(dy, dx) - yaw)))
        w += 0.25 * (float(np.clip(1.8 * err, -1.0, 1.0)) - w)
        v += 0.15 * (float(np.clip(0.8 * (np.hypot(dx, dy) - keep_m), 0.0, v_max)) - v)
        out.append([t, x, y, yaw])
        x += v * np.cos(yaw) * dt
        y += v * np.sin(yaw) * dt
        yaw += w * dt
    return RobotPath(np.asarray(out))


def _ego_motion(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    kind = "corridor" if rng.random() < 0.6 else "classroom"
    speed = float(rng.uniform(0.7, 1.1))
    length = max(20.0, duration * speed + 8.0) if kind == "corridor" else 12.5
    room, amb = _common(rng, kind, length)
    start = np.array([2.5, float(np.clip(0.0, room.y_lo, room.y_hi))])
    traj = Trajectory(_extend(_leading_path(rng, room, start, speed), duration + 1))
    robot = _follow(traj, duration + 1.0, float(rng.uniform(2.0, 3.0)), 1.0)
    plan = _Plan(room, amb, (random_person(rng, amb), traj), robot=robot, clutter=0.4)
    return _assemble(
        "ego_motion",
        plan,
        rng,
        ("ego_motion", "camera_motion"),
        {"speed_mps": round(speed, 3)},
        (1.5, 15.0),
    )


# -- groups, crowds and elevated views --
_VFOV_HALF = np.arctan(96.0 / 274.5)  # the default 256×192, 50° camera


def _viewpoint(
    rng: np.random.Generator, elevated: bool, far_m: float = 9.0, drone_p: float = 0.0
) -> tuple[dict[str, float], float, float]:
    """Camera mounting and the ground range ``(x_lo, x_hi)`` where walkers stay fully in view.

    Elevated: 3–10 m up (a mast, a balcony, a gantry: the public thermal benchmarks' view),
    pitched so that the optical axis meets the ground 8–25 m ahead; with probability
    ``drone_p`` a drone's view instead, 10–22 m up looking 35–60° down (people 10–25 px
    high, seen from above, as in HIT-UAV). Else the robot's own 0.4–1.5 m, level or slightly
    down.
    """
    if not elevated:
        h = float(rng.uniform(0.4, 1.5))
        return {"camera_height_m": h, "camera_pitch_deg": float(rng.uniform(0.0, 6.0))}, 2.5, far_m
    if rng.random() < drone_p:
        h = float(rng.uniform(10.0, 22.0))
        pitch = float(np.deg2rad(rng.uniform(35.0, 60.0)))
        near = h / np.tan(min(pitch + _VFOV_HALF * 0.7, np.deg2rad(88.0)))
        far = h / np.tan(pitch - _VFOV_HALF * 0.7)
        vp = {"camera_height_m": h, "camera_pitch_deg": float(np.rad2deg(pitch))}
        return vp, float(near + 0.5), float(max(far - 0.5, near + 3.0))
    h = float(rng.uniform(3.0, 10.0))
    pitch = float(np.arctan2(h, rng.uniform(8.0, 25.0)))
    near = h / np.tan(pitch + _VFOV_HALF * 0.85)
    far_ang = pitch - _VFOV_HALF * 0.75
    # Head and feet both in view: feet above the lower edge, the head below the upper one.
    far = 35.0 if far_ang <= np.deg2rad(2.0) else min(35.0, (h - 1.9) / np.tan(far_ang))
    vp = {"camera_height_m": h, "camera_pitch_deg": float(np.rad2deg(pitch))}
    return vp, float(near + 0.8), float(max(far, near + 4.0))


def _offset_path(wp: np.ndarray, lateral_m: float, lag_s: float) -> np.ndarray:
    """A companion's waypoints: ``lateral_m`` left of the walking direction, ``lag_s`` later."""
    xy = wp[:, 1:]
    d = np.gradient(xy, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(n > 1e-6, d / np.maximum(n, 1e-6), 0.0)
    # Hold the last heading through stops so the companion stays beside, not in front.
    for i in range(1, len(d)):
        if not d[i].any():
            d[i] = d[i - 1]
    left = np.stack([-d[:, 1], d[:, 0]], -1)
    out = wp.copy()
    out[:, 1:] = xy + lateral_m * left
    out[:, 0] += lag_s
    return out


def _side_by_side(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    elevated = rng.random() < 0.4
    room, amb = _common(
        rng, outdoor_p=1.0 if elevated else 0.6, length_m=40.0 if elevated else None
    )
    vp, x_lo, x_hi = _viewpoint(rng, elevated, _far(room, 9.0), drone_p=0.25)
    x_hi = min(x_hi, room.x_hi - 1.0)
    speed = float(rng.uniform(0.7, 1.4))
    gap = float(rng.uniform(0.55, 0.95)) * (1 if rng.random() < 0.5 else -1)
    y_lo, y_hi = room.y_lo + abs(gap), room.y_hi - abs(gap)
    if y_lo > y_hi:  # a corridor too narrow for this gap (a few seeds in 400): walk closer
        gap = float(np.copysign(0.45 * (room.y_hi - room.y_lo), gap))
        y_lo, y_hi = room.y_lo + abs(gap), room.y_hi - abs(gap)
    wp = _wander(rng, duration, x_lo, x_hi, y_lo, y_hi, speed, pause_p=0.3)
    target = random_person(rng, amb)
    # The companion: similar build and clothing (a pair of friends or colleagues).
    twin = replace(
        random_person(rng, amb),
        upper_c=target.upper_c + float(rng.uniform(-0.8, 0.8)),
        lower_c=target.lower_c + float(rng.uniform(-0.8, 0.8)),
        height_m=target.height_m + float(rng.uniform(-0.1, 0.1)),
    )
    wp2 = _offset_path(wp, gap, float(rng.uniform(-0.3, 0.3)))
    wp2[0, 0] = min(wp2[0, 0], 0.0)
    plan = _Plan(
        room,
        amb,
        (target, Trajectory(_extend(wp, duration + 1))),
        [(twin, Trajectory(_extend(wp2, duration + 1)))],
        clutter=0.4,
        viewpoint=vp,
    )
    if rng.random() < 0.4:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "side_by_side",
        plan,
        rng,
        ("distractor", "similar_object", "group") + (("elevated",) if elevated else ()),
        {"gap_m": round(abs(gap), 2), "speed_mps": round(speed, 3)},
        (1.5, 15.0),
    )


def _crowd(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    elevated = rng.random() < 0.5
    kind = None if elevated or rng.random() < 0.7 else "classroom"
    room, amb = _common(rng, kind, outdoor_p=1.0, length_m=40.0 if elevated else None)
    vp, x_lo, x_hi = _viewpoint(rng, elevated, _far(room, 9.0), drone_p=0.25)
    x_hi = min(x_hi, room.x_hi - 1.0)
    speed = float(rng.uniform(0.8, 1.4))
    wp = _wander(rng, duration, x_lo, x_hi, room.y_lo, room.y_hi, speed, pause_p=0.2)
    plan = _Plan(
        room,
        amb,
        (random_person(rng, amb), Trajectory(_extend(wp, duration + 1))),
        clutter=0.3,
        viewpoint=vp,
    )
    n = int(rng.integers(4, 9))
    for _ in range(n):
        s2 = float(rng.uniform(0.6, 1.6))
        if rng.random() < 0.5:  # crossing the view, overtaking or meeting the target
            y0 = room.y_lo if rng.random() < 0.5 else room.y_hi
            x = float(rng.uniform(x_lo, x_hi))
            pts = [np.array([x, y0]), np.array([x + float(rng.uniform(-3, 3)), -y0])]
            pts[1][0] = float(np.clip(pts[1][0], x_lo, x_hi))
            w2 = _walk_through(pts * 4, s2, rng, 0.1, t0=-float(rng.uniform(0.0, 8.0)))
        else:
            w2 = _wander(rng, duration, x_lo, x_hi, room.y_lo, room.y_hi, s2, 0.3)
        plan.others.append((random_person(rng, amb), Trajectory(_extend(w2, duration + 1))))
    return _assemble(
        "crowd",
        plan,
        rng,
        ("distractor", "crowd", "occlusion") + (("elevated",) if elevated else ()),
        {"n_others": n},
        (1.5, 15.0),
    )


def _elevated(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    vp, x_lo, x_hi = _viewpoint(rng, True, drone_p=0.35)
    # The walkable area must reach as far as the view does.
    room, amb = _common(rng, outdoor_p=1.0, length_m=max(x_hi + 2.0, float(rng.uniform(18, 32))))
    x_hi = min(x_hi, room.x_hi - 1.0)
    speed = float(rng.uniform(0.7, 1.6))
    wp = _wander(rng, duration, x_lo, x_hi, room.y_lo, room.y_hi, speed, pause_p=0.25)
    plan = _Plan(
        room,
        amb,
        (random_person(rng, amb), Trajectory(_extend(wp, duration + 1))),
        viewpoint=vp,
    )
    for _ in range(int(rng.integers(0, 3))):
        plan.others.append(_distractor(rng, duration, amb, room, seated_p=0.1))
    return _assemble("elevated", plan, rng, ("elevated", "small_target"), {}, (1.5, 15.0))


def _hand_motion(rng: np.random.Generator) -> dict[str, float]:
    """One person's way of holding a camera (:class:`~.handheld.Handheld`'s fields)."""
    return {
        "sway_yaw_deg": float(rng.uniform(0.3, 1.5)),
        "sway_pitch_deg": float(rng.uniform(0.3, 1.2)),
        "sway_roll_deg": float(rng.uniform(0.2, 1.0)),
        "tremor_deg": float(rng.uniform(0.03, 0.15)),
        "bob_m": float(rng.uniform(0.01, 0.03)),
        "step_hz": float(rng.uniform(1.6, 2.1)),
        "seed": int(rng.integers(1 << 31)),
    }


def _handheld(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    """Someone films the target with a camera in the hand, or carries a handheld SLAM rig
    (camera and LiDAR on one plate) at 1.2–1.7 m: standing (45 %) or walking after the target."""
    walking = rng.random() < 0.55
    speed = float(rng.uniform(0.8, 1.4))
    sits: tuple = ()
    bends: tuple = ()
    if walking:
        length = max(20.0, duration * speed + 8.0)
        if rng.random() < 0.5:
            room, amb = _common(rng, outdoor_p=1.0, length_m=length)
        else:
            room, amb = _common(rng, "corridor" if rng.random() < 0.6 else "classroom", length)
        # The target leads down the area; the carrier keeps 2.5–4.5 m behind.
        path = _leading_path(rng, room, np.array([3.0, 0.0]), speed)
        traj = Trajectory(_extend(path, duration + 1))
        robot = _follow(traj, duration + 1.0, float(rng.uniform(2.5, 4.5)), 1.5)
    else:
        room, amb = _common(rng)
        wp = _wander(rng, duration, 2.5, _far(room, 9.0), room.y_lo, room.y_hi, speed)
        wp, sits = _maybe_sit(rng, wp, 0.25)
        sits, bends = _sit_or_bend(sits)
        traj = Trajectory(_extend(wp, duration + 1), sits, bends)
        robot = RobotPath.static()
    plan = _Plan(
        room,
        amb,
        (random_person(rng, amb), traj),
        robot=robot,
        clutter=0.4,
        viewpoint={
            "camera_height_m": float(rng.uniform(1.2, 1.7)),
            "camera_pitch_deg": float(rng.uniform(-2.0, 8.0)),
        },
        handheld=_hand_motion(rng),
    )
    if rng.random() < 0.5:
        plan.others.append(_distractor(rng, duration, amb, room))
    tags = ("handheld", "camera_motion") + (("ego_motion",) if walking else ())
    tags += (("sitting",) if sits else ()) + (("bending",) if bends else ())
    return _assemble(
        "handheld", plan, rng, tags, {"walking": walking, "speed_mps": round(speed, 3)}, (1.5, 15.0)
    )


def _weather(rng: np.random.Generator, duration: float) -> ScenarioSpec:
    """Fog (50 %) or rain (25 %) outdoors, or a fire's smoke indoors (25 %): the target wanders
    2.5–12 m ahead through the medium (:mod:`.weather`)."""
    kind = str(rng.choice(["fog", "fog", "rain", "smoke"]))
    if kind == "smoke":
        room, amb = _common(rng, outdoor_p=0.0)
        amb += float(rng.uniform(2.0, 8.0))  # air warmed by the fire
        # Smoke's sub-micron particles blind the visible and the LiDAR long before the LWIR.
        w = {
            "visibility_m": float(rng.uniform(3.0, 20.0)),
            "ir_ratio": float(rng.uniform(0.02, 0.1)),
        }
        w |= {"backscatter": float(rng.uniform(0.05, 0.15)), "damp": 1.0, "sky_offset_k": 0.0}
    else:
        room, amb = _common(rng, outdoor_p=1.0)
        if kind == "fog":  # cool, still air; visual range 40–400 m
            amb = float(rng.uniform(-2.0, 14.0))
            vis = float(np.exp(rng.uniform(np.log(40.0), np.log(400.0))))
            w = {"visibility_m": vis, "ir_ratio": float(rng.uniform(0.3, 1.0))}
            w |= {
                "backscatter": float(rng.uniform(0.02, 0.06)),
                "damp": float(rng.uniform(0.25, 0.5)),
            }
            w["sky_offset_k"] = float(rng.uniform(0.5, 2.0))
        else:  # rain: large drops, little extinction over tens of metres, low clouds
            amb = float(rng.uniform(2.0, 20.0))
            w = {
                "visibility_m": float(rng.uniform(500.0, 3000.0)),
                "ir_ratio": float(rng.uniform(0.7, 1.0)),
            }
            w |= {
                "backscatter": float(rng.uniform(0.001, 0.005)),
                "damp": float(rng.uniform(0.35, 0.6)),
            }
            w["sky_offset_k"] = float(rng.uniform(2.0, 5.0))
    speed = float(rng.uniform(0.7, 1.4))
    wp = _wander(rng, duration, 2.5, min(_far(room, 9.0), 12.0), room.y_lo, room.y_hi, speed)
    target = random_person(rng, amb)
    if kind != "smoke":  # wet clothing and hair drift towards the air's temperature
        k = float(rng.uniform(0.6, 0.85))
        wet = {
            f: amb + k * (getattr(target, f) - amb)
            for f in ("upper_c", "lower_c", "shin_c", "hair_c")
        }
        target = replace(target, **wet)
    plan = _Plan(
        room, amb, (target, Trajectory(_extend(wp, duration + 1))), weather={"kind": kind, **w}
    )
    if rng.random() < 0.5:
        plan.others.append(_distractor(rng, duration, amb, room))
    return _assemble(
        "weather",
        plan,
        rng,
        ("weather", "low_visibility"),
        {"speed_mps": round(speed, 3)},
        (-3.0, 12.0),
    )


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "walk",
            "target wanders 2.5–8 m ahead (outdoors, 60 %: up to 20 m), pauses, may sit "
            "down; a bystander may sit or walk behind",
            _walk,
        ),
        Scenario(
            "approach_recede",
            "target walks from ~10 m to 1.5–2 m and back (scale change)",
            _approach_recede,
        ),
        Scenario(
            "turn", "target circles and reverses on the spot (heading and pose change)", _turn
        ),
        Scenario(
            "crossing",
            "a second person with the same heat signature crosses at another range",
            _crossing,
        ),
        Scenario(
            "heat_clutter",
            "target passes radiators, heaters, monitors, pipes and warm seats",
            _heat_clutter,
        ),
        Scenario(
            "low_contrast",
            "warm room (~30 °C), insulating clothing: target barely warmer than the background",
            _low_contrast,
        ),
        Scenario(
            "occlusion",
            "target walks behind a desk (legs hidden) and a cabinet (brief full occlusion)",
            _occlusion,
        ),
        Scenario(
            "exit_reenter",
            "target leaves the field of view sideways, waits, re-enters",
            _exit_reenter,
        ),
        Scenario(
            "ego_motion",
            "the robot drives, following the target down a corridor or room",
            _ego_motion,
        ),
        Scenario(
            "side_by_side",
            "two similar people walk side by side (indoors, outdoors, or seen from 3–10 m up)",
            _side_by_side,
        ),
        Scenario(
            "crowd",
            "4–8 other people cross, overtake and meet the target (ground level or elevated)",
            _crowd,
        ),
        Scenario(
            "elevated",
            "camera 3–10 m up (or a drone's 10–22 m) looking down on a park, street or plaza; "
            "small walking people",
            _elevated,
        ),
        Scenario(
            "handheld",
            "the camera (or a handheld camera + LiDAR rig) is held in the hand at 1.2–1.7 m: "
            "sway, tremor and, when its carrier walks after the target, the gait's bob and roll",
            _handheld,
        ),
        Scenario(
            "weather",
            "fog or rain outdoors, or a fire's smoke indoors: thermal contrast fades with range, "
            "the LiDAR's reach shrinks and the medium echoes near the sensor",
            _weather,
        ),
    )
}


def build_scenario(name: str, seed: int, duration_s: float) -> ScenarioSpec:
    """The scenario ``name`` drawn from ``seed`` for a sequence of ``duration_s`` seconds."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; expected one of {', '.join(SCENARIOS)}")
    rng = np.random.default_rng([int(seed), 7])
    return SCENARIOS[name].build(rng, float(duration_s))


def sequence_seed(suite: str, seed: int, index: int) -> int:
    """Seed of sequence ``index`` of ``suite`` at suite seed ``seed`` (suites never share one)."""
    if suite not in _SUITE_CODE:
        raise ValueError(f"unknown suite {suite!r}; expected one of {', '.join(SUITES)}")
    ss = np.random.SeedSequence([_SUITE_CODE[suite], int(seed), int(index)])
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def suite_plan(suite: str, seed: int, n_sequences: int) -> list[tuple[str, str, int]]:
    """``(sequence name, scenario, sequence seed)`` for a balanced suite.

    Scenarios repeat in blocks of all of them (``len(SCENARIOS)``), each block in a seeded random
    order, so any prefix of ``k·len(SCENARIOS)`` sequences holds every scenario ``k`` times.
    """
    rng = np.random.default_rng([_SUITE_CODE.get(suite, 0), int(seed), 99])
    names = list(SCENARIOS)
    order: list[str] = []
    while len(order) < n_sequences:
        order += [names[i] for i in rng.permutation(len(names))]
    return [
        (f"{suite}_{i:04d}_{order[i]}", order[i], sequence_seed(suite, seed, i))
        for i in range(n_sequences)
    ]

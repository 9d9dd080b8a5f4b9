"""Articulated walkers: body shape, clothing temperatures, paths, a gait cycle, turning and sitting.

A person is 16 primitives (head, neck, torso, pelvis, upper/lower arms, hands, thighs, shins,
feet) posed from a few joint angles. The walking gait is driven by the distance travelled (phase
``2π·s / stride``), so a standing person does not swing their legs; its amplitude scales with
speed. Turning follows the direction of motion, smoothed over about half a second, which also
makes a reversal look like turning on the spot. Sitting blends the hip and knee angles to 90° and
lowers the pelvis to seat height; bending (picking something up) pitches the upper body forward
about the hips by up to 80°, with the knees a little bent and the arms hanging.

Accessories (SIM_VERSION 4): glasses (a lens band at eye height, near the air's temperature:
glass is opaque in the 8–14 µm band and thermally apart from the skin) and one carried object —
a backpack, a shoulder bag, a bag in one hand (that arm swings less) or a box held in front with
both forearms forward. A carried object is a 17th primitive (index :data:`CARRIED`), cast,
z-buffered and seen by the LiDAR like the body, and inside the person's box.

World frame: x, y on the floor, z up, metres. Body frame: x forward, y left, z up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .raycast import Capsule, Ellipsoid, Primitive

__all__ = [
    "CARRIED",
    "CARRY_KINDS",
    "N_PARTS",
    "PARTS",
    "Person",
    "PersonSpec",
    "Pose",
    "Trajectory",
    "random_person",
]

PARTS = (
    "head",
    "neck",
    "torso",
    "pelvis",
    "upper_arm_l",
    "upper_arm_r",
    "fore_arm_l",
    "fore_arm_r",
    "thigh_l",
    "thigh_r",
    "shin_l",
    "shin_r",
    "foot_l",
    "foot_r",
    "hand_l",
    "hand_r",
)
N_PARTS = len(PARTS)
HEAD = 0
#: primitive index of a carried object (after the 16 body parts; absent when nothing is carried)
CARRIED = N_PARTS
CARRY_KINDS = ("", "backpack", "shoulder_bag", "hand_bag", "box")


@dataclass(frozen=True)
class PersonSpec:
    """Body and thermal appearance of one person.

    Temperatures are surface temperatures in °C (what the camera sees before emissivity): skin of
    the face and hands, hair, and the outer surface of clothing, which sits between skin and room
    temperature according to its insulation.
    """

    height_m: float = 1.75
    width_scale: float = 1.0
    face_c: float = 34.5
    hair_c: float = 29.0
    neck_c: float = 34.0
    upper_c: float = 29.0
    lower_c: float = 27.5
    shin_c: float = 27.0
    forearm_c: float = 29.0
    shoes_c: float = 25.0
    hand_c: float = 32.0
    skin_emissivity: float = 0.98
    cloth_emissivity: float = 0.95
    reflectivity: float = 0.35
    rgb_upper: tuple[float, float, float] = (0.2, 0.3, 0.6)
    rgb_lower: tuple[float, float, float] = (0.15, 0.15, 0.2)
    rgb_skin: tuple[float, float, float] = (0.8, 0.6, 0.5)
    glasses: bool = False
    glasses_c: float = 24.0
    carry: str = ""
    carry_side: int = 1
    carry_c: float = 22.0
    carry_rgb: tuple[float, float, float] = (0.2, 0.2, 0.2)

    def __post_init__(self) -> None:
        if self.carry not in CARRY_KINDS:
            raise ValueError(f"PersonSpec: carry {self.carry!r}; expected one of {CARRY_KINDS}")

    def part_temps_c(self) -> np.ndarray:
        """``(N_PARTS,)`` float32 surface temperature per part (head: the face value)."""
        u, lo = self.upper_c, self.lower_c
        # Loose trouser legs sit off the skin below the knee: shins run cooler than thighs.
        sh = self.shin_c
        return np.array(
            [
                self.face_c,
                self.neck_c,
                u,
                lo,
                u,
                u,
                self.forearm_c,
                self.forearm_c,
                lo,
                lo,
                sh,
                sh,
                self.shoes_c,
                self.shoes_c,
                self.hand_c,
                self.hand_c,
            ],
            dtype=np.float32,
        )

    def part_emissivity(self) -> np.ndarray:
        e = np.full(N_PARTS, self.cloth_emissivity, dtype=np.float32)
        e[[0, 1]] = self.skin_emissivity
        if self.hand_c > self.upper_c:  # bare hands (no gloves)
            e[[14, 15]] = self.skin_emissivity
        if self.forearm_c > self.upper_c:  # bare forearms (short sleeves)
            e[[6, 7]] = self.skin_emissivity
        return e

    def part_rgb(self) -> np.ndarray:
        rgb = np.array([self.rgb_upper] * N_PARTS, dtype=np.float32)
        rgb[[0, 1]] = self.rgb_skin
        rgb[[3, 8, 9, 10, 11]] = self.rgb_lower
        rgb[[12, 13]] = (0.1, 0.1, 0.1)
        rgb[[14, 15]] = self.rgb_skin
        if self.forearm_c > self.upper_c:
            rgb[[6, 7]] = self.rgb_skin
        return rgb


def with_accessories(spec: PersonSpec, ambient_c: float) -> PersonSpec:
    """``spec`` with glasses and a carried object drawn for it (SIM_VERSION 4).

    The draws come from a generator seeded by the person's own measurements, not from the
    scenario's generator, so a scene keeps its layout, paths and people from version 3 and only
    gains the accessories (a clean before/after comparison).
    """
    from dataclasses import replace

    g = np.random.default_rng(
        [round(spec.height_m * 1e6), round(spec.width_scale * 1e6), round(spec.face_c * 1e6)]
    )
    glasses = bool(g.random() < 0.3)
    u = g.random()
    carry = (
        "backpack" if u < 0.18 else "shoulder_bag" if u < 0.28 else "hand_bag" if u < 0.38 else ""
    )
    if carry == "" and g.random() < 0.06:
        carry = "box"
    return replace(
        spec,
        glasses=glasses,
        # A lens sits in front of the skin, warmed a little by it; the rest is the surroundings.
        glasses_c=float(ambient_c + g.uniform(0.2, 0.45) * (spec.face_c - ambient_c)),
        carry=carry,
        carry_side=1 if g.random() < 0.5 else -1,
        # Bags and boxes sit between the air and the clothes' surface (nearer the air).
        carry_c=float(ambient_c + g.uniform(0.2, 0.9) * (spec.upper_c - ambient_c)),
        carry_rgb=tuple(float(c) for c in g.uniform(0.05, 0.7, size=3)),
    )


def random_person(
    rng: np.random.Generator, ambient_c: float, insulation: float | None = None
) -> PersonSpec:
    """A plausible adult at room temperature ``ambient_c``.

    Clothing surface temperature is ``T_amb + k·(T_skin − T_amb)`` with ``k`` from 0.15 (an
    insulating jacket) to 0.75 (a thin shirt); ``insulation`` (0..1) fixes it, else it is random
    (colder air, warmer clothes).
    """
    # Skin temperature follows the room a little (vasodilation in a warm room).
    skin = float(rng.uniform(33.0, 34.5)) + max(0.0, ambient_c - 26.0) * 0.25
    if insulation is None:
        # Cold air: coats, jackets (outer surface close to the air); warm: shirts.
        lo = float(np.clip((12.0 - ambient_c) / 14.0, 0.0, 0.7))
        ins = float(rng.uniform(lo, 1.0))
    else:
        ins = insulation
    k_upper = 0.75 - 0.6 * ins
    k_lower = k_upper * float(rng.uniform(0.85, 1.0))
    short_sleeves = bool(rng.random() < 0.35 * (1 - ins))
    upper = ambient_c + k_upper * (skin - ambient_c)
    forearm = skin - 1.0 if short_sleeves else ambient_c + 0.9 * k_upper * (skin - ambient_c)
    cloth = rng.uniform(0.05, 0.8, size=3)
    child = rng.random() < 0.1
    spec = PersonSpec(
        height_m=float(rng.uniform(1.0, 1.5) if child else rng.uniform(1.52, 1.98)),
        width_scale=float(rng.uniform(0.8, 0.95) if child else rng.uniform(0.85, 1.25)),
        face_c=skin + float(rng.uniform(0.3, 1.2)),
        # Hands run cooler than the face, more so in cold air; gloves in the cold.
        hand_c=float(
            ambient_c + 0.9 * k_upper * (skin - ambient_c)
            if ambient_c < 6.0 and rng.random() < 0.5
            else skin - float(rng.uniform(0.5, 2.0)) - max(0.0, 18.0 - ambient_c) * 0.2
        ),
        hair_c=ambient_c + float(rng.uniform(0.35, 0.6)) * (skin - ambient_c),
        neck_c=skin,
        upper_c=float(upper),
        lower_c=float(ambient_c + k_lower * (skin - ambient_c)),
        shin_c=float(ambient_c + k_lower * float(rng.uniform(0.8, 0.95)) * (skin - ambient_c)),
        forearm_c=float(forearm),
        shoes_c=ambient_c + float(rng.uniform(0.5, 2.5)),
        reflectivity=float(rng.uniform(0.2, 0.6)),
        rgb_upper=tuple(float(c) for c in cloth),
        rgb_lower=tuple(float(c) for c in rng.uniform(0.05, 0.5, size=3)),
        rgb_skin=tuple(float(c) for c in np.array([0.85, 0.65, 0.55]) * rng.uniform(0.4, 1.0)),
    )
    return with_accessories(spec, ambient_c)


@dataclass(frozen=True)
class Pose:
    """A person's state at one instant: floor position, heading, gait phase, speed, sitting."""

    x: float
    y: float
    yaw: float
    phase: float
    speed: float
    sit: float
    bend: float = 0.0


@dataclass
class Trajectory:
    """Path through waypoints ``(t_s, x, y)`` (linear between them) plus sitting intervals.

    Heading follows the velocity, is held while standing, and is smoothed over ``turn_s``.
    ``sit_intervals`` are ``(t_start, t_end)`` spans during which the person sits (the path should
    be stationary there); the transition takes ``sit_ramp_s``. ``bend_intervals`` are spans
    during which they bend down (to pick something up), with a ``bend_ramp_s`` transition.
    """

    waypoints: np.ndarray
    sit_intervals: tuple[tuple[float, float], ...] = ()
    bend_intervals: tuple[tuple[float, float], ...] = ()
    initial_yaw: float | None = None
    turn_s: float = 0.5
    sit_ramp_s: float = 1.2
    bend_ramp_s: float = 0.8
    stride_m: float = 1.4
    _dense: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        wp = np.asarray(self.waypoints, dtype=np.float64).reshape(-1, 3)
        if np.any(np.diff(wp[:, 0]) <= 0):
            raise ValueError("trajectory: waypoint times must increase")
        self.waypoints = wp
        dt = 0.01
        t = np.arange(wp[0, 0], wp[-1, 0] + dt, dt)
        x = np.interp(t, wp[:, 0], wp[:, 1])
        y = np.interp(t, wp[:, 0], wp[:, 2])
        vx, vy = np.gradient(x, dt), np.gradient(y, dt)
        speed = np.hypot(vx, vy)
        moving = speed > 0.05
        yaw = np.arctan2(vy, vx)
        first = self.initial_yaw
        if first is None:
            first = float(yaw[np.argmax(moving)]) if moving.any() else 0.0
        # Hold the last heading while standing, then unwrap and smooth (a turn takes turn_s).
        idx = np.where(moving, np.arange(len(t)), -1)
        idx = np.maximum.accumulate(idx)
        held = np.where(idx >= 0, yaw[np.maximum(idx, 0)], first)
        held = np.unwrap(held)
        k = max(1, int(self.turn_s / dt))
        pad = np.concatenate([np.full(k, held[0]), held, np.full(k, held[-1])])
        kernel = np.ones(2 * k + 1) / (2 * k + 1)
        smooth = np.convolve(pad, kernel, mode="valid")
        dist = np.concatenate([[0.0], np.cumsum(speed[1:] * dt)])
        # Columns t, x, y, yaw, speed, dist: one search per query interpolates them all.
        self._dense = np.stack([t, x, y, smooth, speed, dist], axis=1)

    @property
    def t_end(self) -> float:
        return float(self.waypoints[-1, 0])

    def pose(self, t_s: float) -> Pose:
        d = self._dense
        tt = d[:, 0]
        sit = 0.0
        for a, b in self.sit_intervals:
            r = self.sit_ramp_s
            sit = max(sit, float(np.clip(min((t_s - a) / r, (b - t_s) / r), 0.0, 1.0)))
        bend = 0.0
        for a, b in self.bend_intervals:
            r = self.bend_ramp_s
            bend = max(bend, float(np.clip(min((t_s - a) / r, (b - t_s) / r), 0.0, 1.0)))
        i = int(np.clip(np.searchsorted(tt, t_s) - 1, 0, len(tt) - 2))
        f = float(np.clip((t_s - tt[i]) / (tt[i + 1] - tt[i]), 0.0, 1.0))
        _, x, y, yaw, speed, dist = (d[i] * (1 - f) + d[i + 1] * f).tolist()
        return Pose(
            x=x,
            y=y,
            yaw=yaw,
            phase=2 * np.pi * dist / self.stride_m,
            speed=speed,
            sit=sit,
            bend=bend,
        )


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a: float) -> np.ndarray:
    """Pitch about the body's y axis (left): positive ``a`` tips +z towards +x (forward)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _limb(start: np.ndarray, angle: float, length: float) -> np.ndarray:
    """End of a limb of ``length`` hanging from ``start``, swung by ``angle`` (forward > 0)."""
    return start + length * np.array([np.sin(angle), 0.0, -np.cos(angle)])


@dataclass(frozen=True)
class Person:
    """A person walking along a trajectory: ``primitives(t)`` gives the posed body."""

    spec: PersonSpec
    trajectory: Trajectory

    def primitives(self, t_s: float) -> tuple[list[Primitive], Pose]:
        """World-frame primitives (:data:`PARTS`, then a carried object, if any) and the pose."""
        p = self.trajectory.pose(t_s)
        s = self.spec
        h, w = s.height_m, s.width_scale
        k = h / 1.75  # body proportions scale with height, girth with width_scale too
        bend = p.bend * (1 - p.sit)
        # Swing amplitude grows with speed (a stroll swings less than a brisk walk) and vanishes
        # when seated or bending; the angles are typical sagittal-plane gait ranges.
        a = float(np.clip(p.speed / 1.2, 0.0, 1.0)) * (1 - p.sit) * (1 - bend)
        ph = p.phase
        hip_swing = np.deg2rad(24) * a * np.sin(ph)
        knee = np.deg2rad(5) + np.deg2rad(38) * a * np.maximum(0, np.sin(ph + 1.3))
        knee_r = np.deg2rad(5) + np.deg2rad(38) * a * np.maximum(0, np.sin(ph + 1.3 + np.pi))
        sit90 = np.pi / 2 * p.sit
        # Bending down: knees flex by up to 40° (thighs forward, shins back by half of it each,
        # the hips lowered so that the feet stay on the floor) and the trunk pitches up to 80°.
        flex = np.deg2rad(40) * bend
        hip_l, hip_r = hip_swing + sit90 + flex / 2, -hip_swing + sit90 + flex / 2
        knee_l, knee_r = knee * (1 - p.sit) + sit90 + flex, knee_r * (1 - p.sit) + sit90 + flex
        arm = np.deg2rad(18) * a * np.sin(ph)
        elbow = np.deg2rad(15 + 10 * a) * (1 - p.sit) * (1 - bend) + np.deg2rad(70) * p.sit
        elbow += np.deg2rad(8) * bend

        thigh, shin = 0.245 * h, 0.245 * h
        hip_z = 0.53 * h * (1 - p.sit) + 0.50 * p.sit - (thigh + shin) * (1 - np.cos(flex / 2))
        pelvis = np.array([0.0, 0.0, hip_z])
        P = _rot_y(np.deg2rad(80) * bend)

        def up(v: np.ndarray) -> np.ndarray:  # a point of the upper body, pitched about the hips
            return v if bend == 0 else pelvis + P @ (v - pelvis)

        torso0 = pelvis + np.array([-0.02 * p.sit, 0.0, 0.15 * h])
        torso_c = up(torso0)
        shoulder_z = hip_z + 0.29 * h
        neck0 = np.array([0.0, 0.0, shoulder_z])
        head_c = up(np.array([0.01 * h, 0.0, shoulder_z + 0.115 * h]))
        hy, sy = 0.052 * h * w, 0.105 * h * w

        # A bag in one hand: that arm hangs nearly still; a box: both forearms forward.
        carry_side = 1 if s.carry_side >= 0 else -1
        joints: list[tuple[str, np.ndarray, np.ndarray, float]] = []
        hands: dict[str, np.ndarray] = {}
        wrists: dict[str, np.ndarray] = {}
        for side, sign, hip_a, knee_a, arm_a in (
            ("l", 1, hip_l, knee_l, arm),
            ("r", -1, hip_r, knee_r, -arm),
        ):
            hj = np.array([0.0, sign * hy, hip_z])
            kn = _limb(hj, hip_a, thigh)
            an = _limb(kn, hip_a - knee_a, shin)
            sh = up(np.array([0.0, sign * sy, shoulder_z]))
            el_a = elbow
            if s.carry == "hand_bag" and sign == carry_side:
                arm_a, el_a = 0.2 * arm_a, np.deg2rad(6)
            elif s.carry == "box" and not p.sit:
                arm_a, el_a = -np.deg2rad(20), np.deg2rad(70)
            el = _limb(sh, -arm_a, 0.186 * h)
            wr = _limb(el, -arm_a + el_a, 0.16 * h)
            hd = _limb(wr, -arm_a + el_a, 0.07 * h)
            hands[side], wrists[side] = hd, wr
            joints += [
                (f"thigh_{side}", hj, kn, 0.072 * k * w),
                (f"shin_{side}", kn, an, 0.05 * k * w),
                (f"upper_arm_{side}", sh, el, 0.045 * k * w),
                (f"fore_arm_{side}", el, wr, 0.037 * k * w),
                (f"hand_{side}", wr, hd, 0.028 * k),
            ]
            joints.append((f"foot_{side}", an, an, 0.0))
        limbs = {name: (j0, j1, r) for name, j0, j1, r in joints}

        R = _rot_z(p.yaw)
        R_up = R @ P
        # Every point of the body in body coordinates, moved to the world in one product.
        names = list(PARTS)
        local = np.zeros((2 * N_PARTS + 1, 3))
        local[0] = head_c
        local[2] = up(neck0 - np.array([0, 0, 0.02 * h]))
        local[3] = up(neck0 + np.array([0, 0, 0.06 * h]))
        local[4] = torso_c
        local[6] = pelvis + np.array([0.0, 0.0, 0.01 * h])
        for name, (j0, j1, _) in limbs.items():
            i = names.index(name)
            if name.startswith("foot"):
                local[2 * i] = j0 + np.array([0.05 * k, 0.0, -0.035 * k])
            else:
                local[2 * i], local[2 * i + 1] = j0, j1
        carried: tuple[tuple[float, float, float], np.ndarray] | None = None
        if s.carry == "backpack":
            local[-1] = up(torso0 + np.array([-(0.115 * k * w + 0.07 * k), 0.0, 0.03 * h]))
            carried = ((0.075 * k, 0.14 * k * w, 0.19 * k), R_up)
        elif s.carry == "shoulder_bag":
            local[-1] = np.array([0.02 * k, carry_side * (0.17 * k * w + 0.05 * k), hip_z])
            carried = ((0.13 * k, 0.045 * k, 0.11 * k), R)
        elif s.carry == "hand_bag":
            local[-1] = hands["l" if carry_side > 0 else "r"] - np.array([0.0, 0.0, 0.12 * k])
            carried = ((0.15 * k, 0.05 * k, 0.12 * k), R)
        elif s.carry == "box":
            local[-1] = (wrists["l"] + wrists["r"]) / 2 + np.array([0.1 * k, 0.0, 0.06 * k])
            carried = ((0.14 * k, 0.19 * k * w, 0.11 * k), R)
        # (The carried object's point is moved on its own: a 33-row product may round the
        # body's points differently from the 32-row one of version 3.)
        origin = np.array([p.x, p.y, 0.0])
        world = (local[:-1] @ R.T + origin).tolist()
        carried_c = tuple((local[-1:] @ R.T + origin)[0].tolist())
        semi = {
            "head": (0.1 * k, 0.078 * k, 0.118 * k),
            "torso": (0.115 * k * w, 0.175 * k * w, 0.19 * h),
            "pelvis": (0.11 * k * w, 0.165 * k * w, 0.09 * h),
            "foot_l": (0.12 * k, 0.05 * k, 0.04 * k),
            "foot_r": (0.12 * k, 0.05 * k, 0.04 * k),
        }
        prims: list[Primitive] = []
        for i, name in enumerate(names):
            if name in semi:
                rot = R_up if name in ("head", "torso") else R
                prims.append(Ellipsoid(tuple(world[2 * i]), rot, semi[name]))
            elif name == "neck":
                prims.append(Capsule(tuple(world[2 * i]), tuple(world[2 * i + 1]), 0.05 * k))
            else:
                prims.append(Capsule(tuple(world[2 * i]), tuple(world[2 * i + 1]), limbs[name][2]))
        if carried is not None:
            prims.append(Ellipsoid(carried_c, carried[1], carried[0]))
        return prims, p

    def head_is_hair(self, pose: Pose, hit_xyz: np.ndarray, head: Ellipsoid) -> np.ndarray:
        """For hit points ``(M, 3)`` on the head: True where hair covers it (back and top)."""
        local = (hit_xyz - np.asarray(head.center)) @ np.asarray(head.R)
        local /= np.asarray(head.semi_axes)
        return (local[:, 0] < -0.15) | (local[:, 2] > 0.55)

    def head_is_glasses(self, hit_xyz: np.ndarray, head: Ellipsoid) -> np.ndarray:
        """For hit points ``(M, 3)`` on the head: True on the lenses of glasses (if worn).

        The lenses are a band across the front of the face at eye height (head-normalised
        coordinates: forward > 0.55, 0.0–0.32 up from the centre, within 0.8 to either side).
        """
        if not self.spec.glasses:
            return np.zeros(len(hit_xyz), bool)
        local = (hit_xyz - np.asarray(head.center)) @ np.asarray(head.R)
        local /= np.asarray(head.semi_axes)
        return (
            (local[:, 0] > 0.55)
            & (local[:, 2] > 0.0)
            & (local[:, 2] < 0.32)
            & (np.abs(local[:, 1]) < 0.8)
        )

"""Indoor rooms of axis-aligned boxes with thermal, LiDAR and visible materials.

A :class:`Scene` is a room shell (four walls, floor, ceiling) plus furniture and heat sources,
each a primitive with a :class:`Material`. Room builders (classroom, corridor, lab) place
furniture at random but keep the people's paths and the robot's own spot clear, so nobody walks
through a desk; scenarios add deliberate occluders on top.

Surface temperature varies over each surface: a vertical gradient (warm air collects under the
ceiling) and a smooth texture of a few world-anchored sinusoids, so the texture moves correctly
when the robot drives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .people import Person
from .raycast import AABB, Capsule, Primitive, RoomShell

__all__ = ["ROOM_KINDS", "Material", "Scene", "build_room", "finalize", "room_box"]

ROOM_KINDS = ("classroom", "corridor", "lab")
#: Wave vectors (1/m) of the temperature texture, shared by all surfaces; phases are per object.
_TEXTURE_K = np.array([[2.1, 0.7, 1.3], [-0.9, 1.9, 2.4], [1.5, -1.7, 0.6]], dtype=np.float32)


@dataclass(frozen=True)
class Material:
    """Thermal (°C, emissivity), LiDAR (diffuse reflectivity 0..1, dropout rate) and RGB albedo."""

    name: str
    temp_c: float
    emissivity: float = 0.93
    reflectivity: float = 0.5
    texture_k: float = 0.15
    grad_k_per_m: float = 0.0
    rgb: tuple[float, float, float] = (0.6, 0.6, 0.6)
    dropout: float = 0.01
    emits_light: bool = False
    #: share of the reflected ``1 − ε`` that is a mirror image (polished floors), not diffuse
    specular: float = 0.0


@dataclass
class Scene:
    """Room, furniture, heat sources and people; static tables indexed by static primitive id.

    Static ids: 0–5 are the room faces (x-lo, x-hi, y-lo, y-hi, floor, ceiling), then objects.
    """

    kind: str
    ambient_c: float
    room: RoomShell
    room_materials: tuple[Material, ...]
    objects: list[tuple[Primitive, Material]] = field(default_factory=list)
    people: list[Person] = field(default_factory=list)
    texture_phase: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    lights: list[tuple[float, float, float]] = field(default_factory=list)
    _tables: dict | None = field(default=None, repr=False)

    @property
    def materials(self) -> list[Material]:
        return list(self.room_materials) + [m for _, m in self.objects]

    def static_primitives(self) -> tuple[list[Primitive], list[int]]:
        prims: list[Primitive] = [self.room] + [p for p, _ in self.objects]
        ids = [0] + [6 + i for i in range(len(self.objects))]
        return prims, ids

    def tables(self) -> dict[str, np.ndarray]:
        """Per static id: ``temp_c, emissivity, texture_k, grad, reflectivity, dropout, rgb``.

        Built once the object list is final (cached; :func:`finalize` resets the cache).
        """
        if self._tables is not None and len(self._tables["temp_c"]) == 6 + len(self.objects):
            return self._tables
        mats = self.materials
        self._tables = {
            "temp_c": np.array([m.temp_c for m in mats], np.float32),
            "emissivity": np.array([m.emissivity for m in mats], np.float32),
            "texture_k": np.array([m.texture_k for m in mats], np.float32),
            "grad": np.array([m.grad_k_per_m for m in mats], np.float32),
            "reflectivity": np.array([m.reflectivity for m in mats], np.float32),
            "dropout": np.array([m.dropout for m in mats], np.float32),
            "rgb": np.array([m.rgb for m in mats], np.float32),
            "emits_light": np.array([m.emits_light for m in mats], bool),
        }
        return self._tables

    def surface_temp_c(
        self, ids: np.ndarray, px: np.ndarray, py: np.ndarray, pz: np.ndarray
    ) -> np.ndarray:
        """Temperature (°C, float32) of static ids ``ids`` at world hit points ``p``."""
        tab = self.tables()
        ph = self.texture_phase[ids]
        tex = np.zeros(ids.shape, np.float32)
        for j in range(3):
            k = _TEXTURE_K[j]
            tex += np.sin(k[0] * px + k[1] * py + k[2] * pz + ph[..., j])
        return (
            tab["temp_c"][ids]
            + tab["grad"][ids] * (pz - np.float32(1.5))
            + tab["texture_k"][ids] * tex / np.float32(1.7)
        ).astype(np.float32)


def _box(x0: float, y0: float, z0: float, x1: float, y1: float, z1: float) -> AABB:
    return AABB((min(x0, x1), min(y0, y1), min(z0, z1)), (max(x0, x1), max(y0, y1), max(z0, z1)))


class _Placer:
    """Rejects furniture footprints that come within ``clearance`` of the kept-clear points."""

    def __init__(self, keep_clear_xy: np.ndarray, clearance: float = 0.45) -> None:
        self.pts = np.asarray(keep_clear_xy, dtype=np.float64).reshape(-1, 2)
        self.clearance = clearance

    def free(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        c = self.clearance
        p = self.pts
        inside = (p[:, 0] > x0 - c) & (p[:, 0] < x1 + c) & (p[:, 1] > y0 - c) & (p[:, 1] < y1 + c)
        return not bool(inside.any())


def _heat(
    name: str,
    rng: np.random.Generator,
    lo: float,
    hi: float,
    eps: float = 0.95,
    refl: float = 0.4,
    rgb: tuple[float, float, float] = (0.3, 0.3, 0.3),
) -> Material:
    return Material(name, float(rng.uniform(lo, hi)), eps, refl, 0.4, 0.0, rgb, 0.02)


def room_box(
    kind: str, rng: np.random.Generator, length_m: float | None = None
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Draw a room's extent: ``(lo, hi)`` corners, metres, robot near the origin facing +x."""
    if kind not in ROOM_KINDS:
        raise ValueError(f"room kind {kind!r}: expected one of {ROOM_KINDS}")
    height = float(rng.uniform(2.7, 3.3))
    if kind == "corridor":
        width = float(rng.uniform(2.4, 3.4))
        length = length_m or float(rng.uniform(16.0, 25.0))
    else:
        width = float(rng.uniform(6.5, 9.5))
        length = length_m or float(rng.uniform(9.0, 13.0))
    y0 = -width * float(rng.uniform(0.35, 0.65))
    return (-1.5, y0, 0.0), (length, y0 + width, height)


def build_room(
    kind: str,
    rng: np.random.Generator,
    ambient_c: float,
    keep_clear_xy: np.ndarray,
    *,
    length_m: float | None = None,
    box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None,
    clutter: float = 0.5,
    heat_sources: float = 0.5,
) -> Scene:
    """A furnished room of ``kind`` in world coordinates with the robot near the origin.

    Args:
        kind: ``classroom``, ``corridor`` or ``lab``.
        rng: the scene's random generator.
        ambient_c: air / reflected temperature, °C.
        keep_clear_xy: ``(K, 2)`` floor points (paths, robot) furniture must stay away from.
        length_m: room extent in +x ahead of the robot (default by kind).
        box: the room's ``(lo, hi)`` corners if already drawn (:func:`room_box`), so that paths
            can be planned inside it first.
        clutter: 0..1, how much furniture.
        heat_sources: 0..1, how many hot objects (radiators, monitors, laptops, pipes, warm seats).
    """
    if kind not in ROOM_KINDS:
        raise ValueError(f"room kind {kind!r}: expected one of {ROOM_KINDS}")
    if box is None:
        box = room_box(kind, rng, length_m)
    lo, hi = tuple(box[0]), tuple(box[1])
    y0, width, length, height = lo[1], hi[1] - lo[1], hi[0], hi[2]
    a = ambient_c
    wall_rgb = tuple(float(c) for c in rng.uniform(0.55, 0.9, 3))
    walls = tuple(
        Material(f"wall_{i}", a + float(rng.uniform(-1.2, 0.8)), 0.94, 0.55, 0.35, 0.25, wall_rgb)
        for i in range(4)
    )
    # Polished floors (vinyl, epoxy, terrazzo) mirror people in the thermal band: a classic
    # distractor below the target; carpet does not.
    polished = rng.random() < (0.15 if kind == "classroom" else 0.6)
    spec = float(rng.uniform(0.5, 0.9))
    floor = Material(
        "floor",
        a - float(rng.uniform(0.8, 2.0)),
        0.9 if polished else 0.95,
        0.35,
        0.3,
        0.0,
        tuple(float(c) for c in rng.uniform(0.2, 0.5, 3)),
        specular=spec if polished else 0.0,
    )
    ceiling = Material(
        "ceiling", a + float(rng.uniform(0.5, 1.8)), 0.93, 0.6, 0.2, 0.0, (0.9, 0.9, 0.88)
    )
    scene = Scene(kind, a, RoomShell(lo, hi), (*walls, floor, ceiling))
    place = _Placer(np.vstack([keep_clear_xy, [[0.0, 0.0], [0.6, 0.0], [1.2, 0.0]]]))
    obj = scene.objects

    def add(p: Primitive, m: Material) -> None:
        obj.append((p, m))

    wood = Material(
        "desk", a + float(rng.uniform(-0.5, 0.5)), 0.9, 0.5, 0.1, 0.0, (0.55, 0.4, 0.25)
    )
    metal = Material(
        "cabinet", a + float(rng.uniform(-0.8, 0.3)), 0.85, 0.7, 0.1, 0.0, (0.45, 0.47, 0.5)
    )
    # Ceiling lights: warm fixtures, and the light sources of the RGB rendering.
    for lx in np.arange(1.5, length - 0.5, 3.0):
        for ly in (y0 + width * 0.3, y0 + width * 0.7) if kind != "corridor" else (y0 + width / 2,):
            add(
                _box(lx - 0.6, ly - 0.15, height - 0.05, lx + 0.6, ly + 0.15, height),
                Material(
                    "light",
                    a + float(rng.uniform(6, 14)),
                    0.9,
                    0.7,
                    0.3,
                    0.0,
                    (1.0, 1.0, 0.95),
                    0.0,
                    emits_light=True,
                ),
            )
            scene.lights.append((float(lx), float(ly), height - 0.1))

    # Radiators under the side walls (hot), pipes along a wall near the ceiling.
    n_rad = round(heat_sources * (4 if kind != "corridor" else 5))
    for _ in range(n_rad):
        x = float(rng.uniform(1.0, length - 1.5))
        side = int(rng.integers(2))
        yy = y0 + 0.02 if side == 0 else y0 + width - 0.12
        if place.free(x, yy, x + 1.2, yy + 0.1):
            add(
                _box(x, yy, 0.15, x + 1.2, yy + 0.1, 0.75),
                _heat("radiator", rng, a + 15, a + 35, 0.9, 0.6, (0.9, 0.9, 0.9)),
            )
    if rng.random() < 0.4 + 0.6 * heat_sources:
        yy = y0 + 0.15 if rng.random() < 0.5 else y0 + width - 0.15
        add(
            Capsule((0.0, yy, height - 0.35), (length - 0.2, yy, height - 0.35), 0.05),
            _heat("pipe", rng, a + 20, a + 45, 0.9, 0.5, (0.7, 0.7, 0.7)),
        )

    if kind == "corridor":
        # Lockers / cabinets and doors along both walls.
        for x in np.arange(1.5, length - 1.0, 2.2):
            if rng.random() > 0.35 + 0.5 * clutter:
                continue
            side = int(rng.integers(2))
            d = float(rng.uniform(0.35, 0.5))
            ya, yb = (y0, y0 + d) if side == 0 else (y0 + width - d, y0 + width)
            if place.free(x, ya, x + 0.9, yb):
                add(_box(x, ya, 0.0, x + 0.9, yb, float(rng.uniform(1.2, 2.0))), metal)
        for x in np.arange(2.0, length, 4.0):
            yy = y0 if rng.random() < 0.5 else y0 + width - 0.03
            add(
                _box(x, yy, 0.0, x + 0.95, yy + 0.03, 2.05),
                Material(
                    "door", a + float(rng.uniform(-1.5, 0.5)), 0.9, 0.5, 0.1, 0.0, (0.5, 0.35, 0.2)
                ),
            )
        return scene

    # Classroom / lab: rows of desks (benches in a lab), chairs, monitors, laptops, cabinets.
    desk_w, desk_d = (1.2, 0.6) if kind == "classroom" else (2.0, 0.8)
    n_rows = int(2 + clutter * 4)
    for row in range(n_rows):
        x = 1.8 + row * float(rng.uniform(1.5, 2.1))
        if x + desk_d > length - 0.5:
            break
        for y in np.arange(
            y0 + 0.6, y0 + width - desk_w - 0.3, desk_w + float(rng.uniform(0.3, 0.9))
        ):
            if rng.random() > 0.5 + 0.5 * clutter or not place.free(x, y, x + desk_d, y + desk_w):
                continue
            top = 0.74
            add(_box(x, y, top - 0.04, x + desk_d, y + desk_w, top), wood)
            add(_box(x + desk_d - 0.03, y, 0.05, x + desk_d, y + desk_w, top - 0.04), wood)
            add(_box(x, y, 0.0, x + desk_d, y + 0.04, top - 0.04), wood)
            add(_box(x, y + desk_w - 0.04, 0.0, x + desk_d, y + desk_w, top - 0.04), wood)
            if rng.random() < 0.25 + 0.6 * heat_sources:
                my = y + float(rng.uniform(0.2, desk_w - 0.6))
                add(
                    _box(x + 0.35, my, top, x + 0.42, my + 0.5, top + 0.35),
                    _heat("monitor", rng, a + 6, a + 16, 0.9, 0.2, (0.05, 0.05, 0.05)),
                )
            elif rng.random() < 0.5 * heat_sources:
                my = y + float(rng.uniform(0.1, desk_w - 0.4))
                add(
                    _box(x + 0.1, my, top, x + 0.35, my + 0.34, top + 0.02),
                    _heat("laptop", rng, a + 8, a + 15, 0.9, 0.3, (0.2, 0.2, 0.22)),
                )
            # A chair behind the desk; some seats are still warm from someone who just left.
            cx = x + desk_d + 0.25
            cy = y + desk_w / 2 - 0.22
            if place.free(cx, cy, cx + 0.45, cy + 0.45):
                warm = rng.random() < 0.3 * heat_sources
                seat_m = (
                    _heat("warm_seat", rng, a + 4, a + 8, 0.92, 0.4, (0.2, 0.2, 0.3))
                    if warm
                    else Material("chair", a, 0.92, 0.4, 0.1, 0.0, (0.2, 0.2, 0.3))
                )
                add(_box(cx, cy, 0.42, cx + 0.45, cy + 0.45, 0.47), seat_m)
                add(_box(cx + 0.4, cy, 0.47, cx + 0.45, cy + 0.45, 0.9), seat_m)
                add(_box(cx + 0.2, cy + 0.2, 0.0, cx + 0.25, cy + 0.25, 0.42), metal)
    # Cabinets against the far wall and the side walls.
    for _ in range(int(1 + clutter * 4)):
        x = float(rng.uniform(2.0, length - 1.0))
        side = int(rng.integers(3))
        w, d, hh = (
            float(rng.uniform(0.6, 1.2)),
            float(rng.uniform(0.4, 0.6)),
            float(rng.uniform(0.9, 2.0)),
        )
        if side == 0:
            x0b, y0b = x, y0
        elif side == 1:
            x0b, y0b = x, y0 + width - d
        else:
            x0b, y0b = length - d, float(rng.uniform(y0, y0 + width - w))
            w, d = d, w
        if place.free(x0b, y0b, x0b + d, y0b + w):
            add(_box(x0b, y0b, 0.0, x0b + d, y0b + w, hh), metal)
    if kind == "lab":
        # Equipment racks run warm over their whole front.
        for _ in range(round(1 + 2 * heat_sources)):
            x = float(rng.uniform(3.0, length - 1.0))
            yb = y0 if rng.random() < 0.5 else y0 + width - 0.6
            if place.free(x, yb, x + 0.6, yb + 0.6):
                add(
                    _box(x, yb, 0.0, x + 0.6, yb + 0.6, 1.9),
                    _heat("rack", rng, a + 5, a + 14, 0.9, 0.3, (0.1, 0.1, 0.1)),
                )
    return scene


def finalize(scene: Scene, rng: np.random.Generator) -> Scene:
    """Draw the per-object texture phases once the object list is complete."""
    n = 6 + len(scene.objects)
    scene._tables = None
    scene.texture_phase = rng.uniform(0, 2 * np.pi, (n, 3)).astype(np.float32)
    return scene

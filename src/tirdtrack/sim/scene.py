"""Indoor rooms and outdoor scenes of boxes, capsules and ellipsoids with their materials.

A :class:`Scene` is a room shell (four walls, floor, ceiling) plus furniture and heat sources,
each a primitive with a :class:`Material`. Room builders (classroom, corridor, lab) place
furniture at random but keep the people's paths and the robot's own spot clear, so nobody walks
through a desk; scenarios add deliberate occluders on top. Outdoor scenes (park, street, plaza)
use a shell 400 m wide whose walls and top are the sky (cold, colder with elevation; no depth, no
LiDAR return) over grass or paving, with trees (cool foliage, warmer trunks), buildings with
glass windows (reflecting the cold sky), sun-heated roads and walls, parked cars (warm engines),
lamps and benches; ``sun`` (0 night … 1 clear midday) sets how much surfaces are heated or
radiatively cooled.

Surface temperature varies over each surface: a vertical gradient (warm air collects under the
ceiling) and a smooth texture of a few world-anchored sinusoids, so the texture moves correctly
when the robot drives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .people import Person
from .raycast import AABB, Capsule, Ellipsoid, Primitive, RoomShell
from .weather import Weather

__all__ = [
    "OUTDOOR_KINDS",
    "ROOM_KINDS",
    "Material",
    "Scene",
    "build_outdoor",
    "build_room",
    "finalize",
    "room_box",
]

ROOM_KINDS = ("classroom", "corridor", "lab")
OUTDOOR_KINDS = ("park", "street", "plaza")
#: Wave vectors (1/m) of the temperature texture, shared by all surfaces; phases are per object.
_TEXTURE_K = np.array([[2.1, 0.7, 1.3], [-0.9, 1.9, 2.4], [1.5, -1.7, 0.6]], dtype=np.float32)
#: Fine texture (grass, leaves, paving, brick): world-anchored value noise, two octaves (m).
_FINE_CELLS_M = (0.12, 0.45, 1.6)


def value_noise(px: np.ndarray, py: np.ndarray, pz: np.ndarray, cell_m: float) -> np.ndarray:
    """Smooth noise in [−1, 1] anchored to world points (trilinear between lattice hashes).

    Deterministic (an integer hash of the lattice cell), so the texture moves with the world
    when the camera moves and is the same in every run.
    """
    x, y, z = (np.asarray(v, np.float32) / np.float32(cell_m) for v in (px, py, pz))
    ix, iy, iz = (np.floor(v).astype(np.int64) for v in (x, y, z))
    fx, fy, fz = x - ix, y - iy, z - iz
    fx, fy, fz = (f * f * (3 - 2 * f) for f in (fx, fy, fz))  # smoothstep
    # The lattice hash is (i·73856093) ^ (j·19349663) ^ (k·83492791), mixed. Its per-axis
    # products and the weights' pair products are shared by the 8 corners, so they are formed
    # once (the same integers and the same float products, in the same order, as corner by
    # corner: bit-identical, ~2× faster).
    a = (ix * 73856093, (ix + 1) * 73856093)
    b = (iy * 19349663, (iy + 1) * 19349663)
    c = (iz * 83492791, (iz + 1) * 83492791)
    w_x = (1 - fx, fx)
    w_y = (1 - fy, fy)
    w_z = (1 - fz, fz)
    out = np.zeros(x.shape, np.float32)
    for dx in (0, 1):
        for dy in (0, 1):
            ab = a[dx] ^ b[dy]
            wxy = w_x[dx] * w_y[dy]
            for dz in (0, 1):
                v = ab ^ c[dz]
                v ^= v >> 13
                v *= 1274126177
                v ^= v >> 16
                v &= 0xFFFF
                hv = v.astype(np.float32)
                hv /= np.float32(32767.5)
                hv -= 1
                out += wxy * w_z[dz] * hv
    return out


_SKY_SHELL_M = 200.0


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
    #: amplitude (K) of the fine texture (grass, foliage, brick)
    fine_k: float = 0.0
    #: lower bound of the surface temperature (the sky's, colder with elevation), °C
    temp_min_c: float = -100.0
    #: the sky: no depth, no LiDAR return
    sky: bool = False
    #: heated from inside (radiators, engines, screens, lamps): weather does not cool it
    heat_source: bool = False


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
    #: temperature of what surfaces reflect (default: the ambient; outdoors partly the sky)
    reflected_c: float | None = None
    #: outdoor daylight for the visible rendering (0 indoors and at night, up to 1 at midday)
    daylight: float = 0.0
    #: the medium between sensors and surfaces (fog, rain, smoke; SIM_VERSION 6)
    weather: Weather = field(default_factory=Weather)
    _tables: dict | None = field(default=None, repr=False)

    @property
    def reflect_c(self) -> float:
        return self.ambient_c if self.reflected_c is None else self.reflected_c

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
            "fine_k": np.array([m.fine_k for m in mats], np.float32),
            "temp_min": np.array([m.temp_min_c for m in mats], np.float32),
            "sky": np.array([m.sky for m in mats], bool),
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
        out = (
            tab["temp_c"][ids]
            + tab["grad"][ids] * (pz - np.float32(1.5))
            + tab["texture_k"][ids] * tex / np.float32(1.7)
        )
        fine_k = tab["fine_k"][ids]
        sel = np.flatnonzero(fine_k > 0)
        if sel.size:
            out = out.astype(np.float32)
            fx, fy, fz = (np.broadcast_to(v, ids.shape).ravel()[sel] for v in (px, py, pz))
            # Each object's own offset, so neighbouring surfaces do not share a pattern.
            off = ph.reshape(-1, 3)[sel] * np.float32(7.0)
            fine = 0.7 * value_noise(fx + off[:, 0], fy + off[:, 1], fz, _FINE_CELLS_M[0])
            fine += 0.5 * value_noise(fx, fy + off[:, 2], fz + off[:, 0], _FINE_CELLS_M[1])
            fine += 0.7 * value_noise(fx + off[:, 1], fy, fz + off[:, 2], _FINE_CELLS_M[2])
            out.ravel()[sel] += fine_k.ravel()[sel] * fine
        return np.maximum(out, tab["temp_min"][ids]).astype(np.float32)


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
    return Material(
        name, float(rng.uniform(lo, hi)), eps, refl, 0.4, 0.0, rgb, 0.02, heat_source=True
    )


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


def build_outdoor(
    kind: str,
    rng: np.random.Generator,
    ambient_c: float,
    keep_clear_xy: np.ndarray,
    *,
    sun: float = 0.5,
    clutter: float = 0.5,
    heat_sources: float = 0.5,
) -> Scene:
    """An outdoor scene of ``kind`` (park, street, plaza), robot near the origin facing +x.

    Args:
        kind: ``park`` (lawn, trees, paths, benches, a building behind), ``street`` (road,
            pavements, facades, parked cars, lamps) or ``plaza`` (paving, buildings, planters).
        rng: the scene's random generator.
        ambient_c: air temperature, °C.
        keep_clear_xy: ``(K, 2)`` ground points (paths, robot) objects must stay away from.
        sun: 0 (night: surfaces cool below the air) … 1 (clear midday: roads and walls hot).
        clutter: 0..1, how many trees, benches, cars.
        heat_sources: 0..1, warm car engines, lamps, vents.
    """
    if kind not in OUTDOOR_KINDS:
        raise ValueError(f"outdoor kind {kind!r}: expected one of {OUTDOOR_KINDS}")
    a = ambient_c
    night = 1.0 - sun
    clear = float(rng.uniform(0.3, 1.0))  # 1 = clear sky (coldest), 0.3 = overcast
    horizon = a - 3.0 - 6.0 * clear
    zenith = a - 12.0 - 38.0 * clear
    # On the shell's walls (200 m away) elevation θ is at z = 200·tanθ: −15 K by ~10°.
    sky = Material(
        "sky",
        horizon,
        1.0,
        0.0,
        1.5 * (1 - clear) + 0.2,
        -0.5 * clear - 0.1,
        (0.6, 0.7, 0.9),
        1.0,
        temp_min_c=zenith,
        sky=True,
    )
    top = replace_material(sky, temp_c=zenith, grad_k_per_m=0.0, name="sky_zenith")
    if kind == "park":
        ground = Material(
            "grass",
            a + 4.0 * sun - 3.0 * night,
            0.97,
            0.4,
            0.05,
            0.0,
            (0.2, 0.45, 0.15),
            0.02,
            fine_k=float(rng.uniform(0.4, 1.2)),
        )
    else:
        ground = Material(
            "paving",
            a + 7.0 * sun - 2.0 * night,
            0.93,
            0.3,
            0.05,
            0.0,
            (0.45, 0.44, 0.42),
            0.01,
            fine_k=float(rng.uniform(0.2, 0.7)),
        )
    S = _SKY_SHELL_M
    scene = Scene(
        kind, a, RoomShell((-S, -S, 0.0), (S, S, 0.8 * S)), (sky, sky, sky, sky, ground, top)
    )
    scene.reflected_c = 0.5 * a + 0.5 * horizon
    scene.daylight = float(0.25 + 0.75 * sun) if sun > 0 else 0.0
    place = _Placer(np.vstack([keep_clear_xy, [[0.0, 0.0], [0.6, 0.0], [1.2, 0.0]]]), 0.6)
    obj = scene.objects

    def add(p: Primitive, m: Material) -> None:
        obj.append((p, m))

    def u(lo: float, hi: float) -> float:
        return float(rng.uniform(lo, hi))

    asphalt = Material(
        "asphalt",
        a + 14.0 * sun - 2.5 * night,
        0.95,
        0.15,
        0.3,
        0.0,
        (0.2, 0.2, 0.22),
        0.02,
        fine_k=0.3,
    )
    if kind in ("street", "park"):
        # A road or path across the view (a thin slab on the ground).
        x0 = u(6.0, 25.0)
        wd = u(2.0, 3.0) if kind == "park" else u(6.0, 9.0)
        add(_box(x0, -60.0, 0.0, x0 + wd, 60.0, 0.02), asphalt)
    # Buildings: facades 15–60 m ahead and to the sides, sun-heated or cooling, with windows.
    n_b = int(rng.integers(1, 4)) + (2 if kind != "park" else 0)
    for _ in range(n_b):
        d = u(18.0, 60.0)
        y = u(-40.0, 40.0)
        w, h, depth = u(8.0, 30.0), u(5.0, 25.0), u(8.0, 15.0)
        side = rng.random() < 0.3 and kind != "park"
        if side:  # a facade parallel to the view axis, beside the walkable area
            yy = (1 if rng.random() < 0.5 else -1) * u(9.0, 16.0)
            lo_b, hi_b = (u(-5.0, 20.0), yy, 0.0), (0.0, yy + np.sign(yy) * depth, h)
            lo_b = (lo_b[0], min(yy, yy + np.sign(yy) * depth), 0.0)
            hi_b = (lo_b[0] + w, max(yy, yy + np.sign(yy) * depth), h)
        else:
            lo_b, hi_b = (d, y - w / 2, 0.0), (d + depth, y + w / 2, h)
        if not place.free(lo_b[0], lo_b[1], hi_b[0], hi_b[1]):
            continue
        wall_t = a + sun * u(2.0, 14.0) - night * u(0.0, 2.0)
        brick = Material(
            "facade",
            wall_t,
            0.92,
            0.5,
            0.3,
            -0.05 * sun,
            tuple(float(c) for c in rng.uniform(0.4, 0.8, 3)),
            0.02,
            fine_k=float(rng.uniform(0.1, 0.5)),
        )
        add(_box(*lo_b, *hi_b), brick)
        # Windows: glass (ε ≈ 0.85) mirrors the sky, so it looks colder than the wall; at night
        # some are warm from the heated rooms behind.
        face_x = lo_b[0] - 0.03
        if side:
            continue
        glass_t = a - 1.0 + night * u(0.0, 6.0)
        glass = Material("window", glass_t, 0.84, 0.1, 0.2, 0.0, (0.3, 0.35, 0.4), 0.3)
        for zz in np.arange(1.0, h - 1.5, 3.0):
            for yw in np.arange(lo_b[1] + 1.0, hi_b[1] - 1.5, u(2.5, 4.0)):
                if rng.random() < 0.8:
                    add(_box(face_x, yw, zz, face_x + 0.03, yw + 1.2, zz + 1.5), glass)
    # Trees: warm-ish trunks (bark in the sun), foliage at air temperature or below (leaves
    # transpire and radiate to the sky), fine texture of leaves.
    n_t = round((3 if kind == "park" else 1) + clutter * (8 if kind == "park" else 4))
    for _ in range(n_t):
        x, y = u(3.0, 40.0), u(-20.0, 20.0)
        r = u(0.1, 0.3)
        if not place.free(x - r - 0.3, y - r - 0.3, x + r + 0.3, y + r + 0.3):
            continue
        ht = u(1.8, 3.5)
        add(
            Capsule((x, y, 0.0), (x, y, ht), r),
            Material(
                "trunk",
                a + sun * u(1.0, 5.0) - night * 0.5,
                0.95,
                0.4,
                0.4,
                0.0,
                (0.35, 0.25, 0.15),
                0.02,
                fine_k=0.3,
            ),
        )
        sa = (u(1.2, 3.0), u(1.2, 3.0), u(1.2, 2.8))
        add(
            Ellipsoid((x, y, ht + sa[2] * 0.8), np.eye(3), sa),
            Material(
                "foliage",
                a - u(0.5, 3.0) - night * u(0.5, 2.5),
                0.96,
                0.3,
                0.3,
                0.0,
                (0.15, 0.4, 0.12),
                0.1,
                fine_k=float(rng.uniform(0.6, 1.5)),
            ),
        )
    # Benches, planters, lamps, parked cars.
    for _ in range(round(1 + clutter * 4)):
        x, y = u(3.0, 25.0), u(-12.0, 12.0)
        w = u(1.2, 2.0)
        if place.free(x, y, x + 0.5, y + w):
            add(
                _box(x, y, 0.4, x + 0.5, y + w, 0.48),
                Material("bench", a + 3.0 * sun, 0.9, 0.5, 0.3, 0.0, (0.5, 0.35, 0.2)),
            )
    for _ in range(round(1 + heat_sources * 3)):
        x, y = u(4.0, 35.0), u(-14.0, 14.0)
        if place.free(x - 0.2, y - 0.2, x + 0.2, y + 0.2):
            hp = u(3.5, 6.0)
            add(
                Capsule((x, y, 0.0), (x, y, hp), 0.07),
                Material("lamp_post", a + sun * 4.0, 0.6, 0.6, 0.1, 0.0, (0.3, 0.3, 0.3)),
            )
            add(
                _box(x - 0.25, y - 0.25, hp, x + 0.25, y + 0.25, hp + 0.3),
                _heat(
                    "lamp", rng, a + 3 + 20 * night, a + 8 + 40 * night, 0.9, 0.5, (0.9, 0.9, 0.8)
                ),
            )
    if kind != "park":
        for _ in range(round(1 + clutter * 5)):
            x, y = u(4.0, 30.0), (1 if rng.random() < 0.5 else -1) * u(3.0, 10.0)
            L_, W_ = u(3.8, 4.8), u(1.7, 1.9)
            along = rng.random() < 0.5
            dx, dy = (L_, W_) if along else (W_, L_)
            if not place.free(x, y, x + dx, y + dy):
                continue
            eps = u(0.3, 0.75)  # painted metal, glossy: reflects the cold sky
            body = Material(
                "car",
                a + sun * u(2.0, 15.0),
                eps,
                0.6,
                0.3,
                0.0,
                tuple(float(c) for c in rng.uniform(0.05, 0.9, 3)),
                0.05,
            )
            add(_box(x, y, 0.3, x + dx, y + dy, 1.0), body)
            cx0, cy0 = (x + 0.25 * dx, y) if along else (x, y + 0.25 * dy)
            cx1, cy1 = (x + 0.8 * dx, y + dy) if along else (x + dx, y + 0.8 * dy)
            add(
                _box(cx0, cy0, 1.0, cx1, cy1, 1.45),
                Material(
                    "car_glass", a - 2.0 + sun * 8.0, 0.85, 0.1, 0.2, 0.0, (0.2, 0.25, 0.3), 0.3
                ),
            )
            warm = rng.random() < 0.3 + 0.5 * heat_sources
            hx0, hy0 = x, y
            hx1, hy1 = (x + 0.22 * dx, y + dy) if along else (x + dx, y + 0.22 * dy)
            add(
                _box(hx0, hy0, 0.3, hx1, hy1, 1.01),
                _heat("engine", rng, a + 8, a + 30, 0.7, 0.6, body.rgb) if warm else body,
            )
            for fx in (0.15, 0.75):
                wx, wy = (x + fx * dx, y - 0.02) if along else (x - 0.02, y + fx * dy)
                add(
                    _box(
                        wx,
                        wy,
                        0.0,
                        wx + (0.6 if along else dx + 0.04),
                        wy + (dy + 0.04 if along else 0.6),
                        0.6,
                    ),
                    Material(
                        "tyre",
                        a + sun * 6.0 + (8.0 if warm else 0.0),
                        0.95,
                        0.1,
                        0.2,
                        0.0,
                        (0.05, 0.05, 0.05),
                    ),
                )
    return scene


def replace_material(m: Material, **changes: object) -> Material:
    from dataclasses import replace

    return replace(m, **changes)

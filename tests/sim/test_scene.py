"""Rooms: extents, furniture kept off the paths, materials."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.raycast import AABB
from tirdtrack.sim.scene import ROOM_KINDS, build_room, finalize, room_box


@pytest.mark.parametrize("kind", ROOM_KINDS)
def test_room_keeps_the_path_clear_and_has_tables_per_id(kind: str) -> None:
    rng = np.random.default_rng(3)
    path = np.stack([np.linspace(1.0, 8.0, 50), np.zeros(50)], axis=1)
    scene = finalize(build_room(kind, rng, 21.0, path, clutter=1.0, heat_sources=1.0), rng)
    lo, hi = scene.room.lo, scene.room.hi
    assert lo[1] < 0 < hi[1] and hi[0] > 8.0 and 2.6 < hi[2] < 3.4
    for prim, mat in scene.objects:
        if isinstance(prim, AABB) and prim.lo[2] < 1.0:
            inside = (
                (path[:, 0] > prim.lo[0])
                & (path[:, 0] < prim.hi[0])
                & (path[:, 1] > prim.lo[1])
                & (path[:, 1] < prim.hi[1])
            )
            assert not inside.any(), mat.name
    tab = scene.tables()
    assert len(tab["temp_c"]) == 6 + len(scene.objects) == len(scene.texture_phase)
    hot = [m.temp_c for _, m in scene.objects if m.name in ("radiator", "pipe", "monitor")]
    assert hot and min(hot) > 21.0 + 5
    # Texture: a few tenths of a kelvin around each surface's temperature.
    ids = np.full(100, 1)
    t = scene.surface_temp_c(
        ids,
        np.linspace(0, 5, 100, dtype=np.float32),
        np.zeros(100, np.float32),
        np.full(100, 1.5, np.float32),
    )
    assert float(np.ptp(t)) < 1.0 and abs(float(t.mean()) - tab["temp_c"][1]) < 0.5


def test_room_box_by_kind() -> None:
    lo, hi = room_box("corridor", np.random.default_rng(0))
    assert 2.4 <= hi[1] - lo[1] <= 3.4 and hi[0] >= 16.0
    with pytest.raises(ValueError, match="room kind"):
        room_box("stadium", np.random.default_rng(0))


def _value_noise_by_corner(px, py, pz, cell_m):
    """The definition, corner by corner: trilinear weights × the mixed lattice hash."""
    x, y, z = (np.asarray(v, np.float32) / np.float32(cell_m) for v in (px, py, pz))
    ix, iy, iz = (np.floor(v).astype(np.int64) for v in (x, y, z))
    fx, fy, fz = ((f * f * (3 - 2 * f)) for f in (x - ix, y - iy, z - iz))
    out = np.zeros(x.shape, np.float32)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                v = ((ix + dx) * 73856093) ^ ((iy + dy) * 19349663) ^ ((iz + dz) * 83492791)
                v = (v ^ (v >> 13)) * 1274126177
                v = v ^ (v >> 16)
                hv = (v & 0xFFFF).astype(np.float32) / np.float32(32767.5) - 1
                w = (fx if dx else 1 - fx) * (fy if dy else 1 - fy) * (fz if dz else 1 - fz)
                out += w * hv
    return out


def test_value_noise_is_bit_identical_to_its_definition() -> None:
    from tirdtrack.sim.scene import value_noise

    g = np.random.default_rng(3)
    for cell in (0.07, 0.45, 1.6):
        p = [g.uniform(-120, 120, (64, 80)).astype(np.float32) for _ in range(3)]
        ref = _value_noise_by_corner(*p, cell)
        got = value_noise(*p, cell)
        assert got.dtype == np.float32 and np.array_equal(got, ref)
        assert got.min() >= -1.0 and got.max() <= 1.0

"""VLP-16 laser table, firing schedule and measurements."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tirdtrack.sim.lidar import (
    ELEVATIONS_DEG,
    FIRING_CYCLE_NS,
    LASER_OF_RING,
    LASER_STEP_NS,
    N_SECTORS,
    RING_OF_LASER,
    Vlp16,
)


def test_elevations_and_rings() -> None:
    assert sorted(ELEVATIONS_DEG) == list(range(-15, 16, 2))
    assert ELEVATIONS_DEG[:4] == (-15, 1, -13, 3)
    assert RING_OF_LASER[0] == 0 and RING_OF_LASER[1] == 8 and RING_OF_LASER[15] == 15
    for ring, laser in enumerate(LASER_OF_RING):
        assert RING_OF_LASER[laser] == ring
    np.testing.assert_allclose(np.rad2deg(Vlp16.ring_elevations_rad()), np.arange(-15, 16, 2))
    assert Vlp16.ring_z_offsets_m()[0] == pytest.approx(0.0112)  # ring 0 = laser 0


def test_firing_times_and_azimuth_step() -> None:
    L = Vlp16(t0_ns=-12_345)
    t, az = L.firing_grid(100, 103)
    # Lasers fire 2.304 µs apart in ID order, sequences every 55.296 µs.
    by_laser = t[list(RING_OF_LASER)]
    np.testing.assert_array_equal(np.diff(by_laser[:, 0]), np.full(15, LASER_STEP_NS))
    np.testing.assert_array_equal(np.diff(t, axis=1), FIRING_CYCLE_NS)
    assert t[0, 0] == -12_345 + 100 * FIRING_CYCLE_NS
    assert L.azimuth_step_deg == pytest.approx(0.19907, abs=1e-5)
    assert az[0, 1] - az[0, 0] == pytest.approx(L.azimuth_step_deg)
    # 10 Hz: 1808.45 sequences per sweep; the sectors tile it without gaps or overlaps.
    assert L.firings_per_sweep == pytest.approx(1e8 / 55_296)
    edges = [L.sector_firings(3, j) for j in range(N_SECTORS)]
    assert all(a[1] == b[0] for a, b in itertools.pairwise(edges))
    assert edges[-1][1] - edges[0][0] in (1808, 1809)
    assert edges[-1][1] == L.sector_firings(4, 0)[0]


def test_directions_are_unit_and_clockwise() -> None:
    L = Vlp16()
    d = L.directions(np.full((16, 1), 90.0))
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    # Clockwise seen from above: 90° points to the sensor's right, −y.
    assert d[7, 0, 1] < -0.99


def test_measure_noise_blind_zone_and_lsb() -> None:
    L = Vlp16(dropout=0.0)
    rng = np.random.default_rng(1)
    true = np.full((16, 2000), 5.0)
    true[:, :10] = 0.5  # inside the blind zone
    true[:, 10:20] = np.inf  # nothing hit
    r, _, keep = L.measure(true, np.full(true.shape, 0.5), np.zeros(true.shape), rng)
    assert not keep[:, :20].any() and keep[:, 20:].all()
    err = r[:, 20:] - 5.0
    assert abs(err.mean()) < 0.002 and err.std() == pytest.approx(0.015, rel=0.1)
    np.testing.assert_allclose(np.mod(r[:, 20:] / 0.002 + 0.5, 1.0) - 0.5, 0.0, atol=1e-6)

"""The one VLP-16 spec: its facts, and that the pcap decoder, the simulator and the check scenes
read it rather than copies of it."""

from __future__ import annotations

import numpy as np

from tirdtrack.core.lidar import VLP16, LidarSpec


def test_vlp16_table_and_timing() -> None:
    # Manual Table 9-1: laser IDs hop between the lower and upper half, 2° apart overall.
    assert VLP16.elevations_deg[:4] == (-15, 1, -13, 3)
    assert VLP16.ring_elevations_deg == tuple(range(-15, 16, 2))
    assert VLP16.beam_spacing_deg == 2.0
    assert VLP16.n_lasers == 16
    # ring 0 = −15° is laser 0, ring 8 = +1° is laser 1, ring 15 = +15° is laser 15.
    assert VLP16.ring_of_laser[:3] == (0, 8, 1)
    assert VLP16.laser_of_ring[8] == 1 and VLP16.laser_of_ring[15] == 15
    assert all(VLP16.laser_of_ring[VLP16.ring_of_laser[i]] == i for i in range(16))
    # 16 firings × 2.304 µs + 18.432 µs idle = 55.296 µs (manual §9.5).
    assert 16 * VLP16.laser_step_ns + 18_432 == VLP16.firing_cycle_ns == 55_296
    assert VLP16.firing_cycle_s == 55.296e-6 and VLP16.laser_step_s == 2.304e-6
    # Laser 0 (−15°) sits 11.2 mm above the optical centre, laser 15 (+15°) 11.2 mm below.
    assert VLP16.z_offsets_mm[0] == 11.2 and VLP16.z_offsets_mm[15] == -11.2


def test_spec_rejects_a_malformed_table() -> None:
    import pytest

    kw = dict(
        laser_step_ns=1, firing_cycle_ns=2, distance_lsb_m=0.002, min_range_m=1.0,
        max_range_m=2.0, rpm_default=600.0, rpm_min=300.0, rpm_max=1200.0,
    )  # fmt: skip
    with pytest.raises(ValueError, match="one z offset per laser"):
        LidarSpec("x", (0, 2), (0.0,), **kw)
    with pytest.raises(ValueError, match="distinct"):
        LidarSpec("x", (0, 0), (0.0, 0.0), **kw)


def test_pcap_decoder_simulator_and_check_scenes_read_the_same_spec() -> None:
    from tirdtrack.convert import synthetic
    from tirdtrack.io import pcap
    from tirdtrack.sim import lidar

    # the simulator's laser table and timing are the spec's objects, not copies
    assert lidar.ELEVATIONS_DEG is VLP16.elevations_deg
    assert lidar.Z_OFFSETS_MM is VLP16.z_offsets_mm
    assert VLP16.firing_cycle_ns == lidar.FIRING_CYCLE_NS
    assert VLP16.laser_step_ns == lidar.LASER_STEP_NS
    sim = lidar.Vlp16()
    assert (sim.rpm, sim.min_range_m, sim.max_range_m, sim.distance_lsb_m) == (
        VLP16.rpm_default,
        VLP16.min_range_m,
        VLP16.max_range_m,
        VLP16.distance_lsb_m,
    )
    # the simulator's ring elevations equal the pcap decoder's, ring by ring
    pcap_ring_elev = np.empty(16)
    pcap_ring_elev[np.asarray(VLP16.ring_of_laser)] = pcap._VLP16_ELEV_DEG
    np.testing.assert_array_equal(sim.ring_elevations_rad(), np.deg2rad(pcap_ring_elev))
    np.testing.assert_array_equal(
        sim.ring_z_offsets_m(), pcap._VLP16_ZOFF_M[list(VLP16.laser_of_ring)]
    )
    assert (pcap._FIRING_S, pcap._LASER_S) == (55.296e-6, 2.304e-6)
    # the check scenes' rings are the same elevations
    np.testing.assert_array_equal(synthetic.VLP16_ELEVATIONS_DEG, pcap_ring_elev)

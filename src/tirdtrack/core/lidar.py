"""The spinning LiDAR's fixed facts: laser table, firing timing, range limits, rotation rates.

One :class:`LidarSpec` per sensor model, read by everything that needs them: the pcap decoder
(``io.pcap``), the simulator's VLP-16 (``sim.lidar``), the analytic check scenes
(``convert.synthetic``), and the depth pipeline's range and beam-spacing defaults
(``convert.depth``). It lives in ``core`` because ``io`` may import nothing else.

:data:`VLP16` (Velodyne VLP-16 User Manual 63-9243 Rev D, reference lidar-and-sensors.md §1.1):
16 lasers in one column, fired in the "hopping" order of Table 9-1 (laser ID 0..15 →
−15°, +1°, −13°, … +15°), each ``z_offsets_mm`` above or below the optical centre (Table 9-1);
one laser every 2.304 µs, a firing sequence of 16 firings + 18.432 µs idle every 55.296 µs
(§9.5); ranges reported in 2 mm steps (§9.3.1.3); 300–1200 rpm, 600 rpm (10 Hz) the default;
returns from about 0.9 m (the blind zone) to 100 m.

``ring`` follows velodyne-decoder 3.x and the ROS driver: laser IDs re-indexed by ascending
elevation, ring 0 = −15°, ring 15 = +15°.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["VLP16", "LidarSpec"]


@dataclass(frozen=True)
class LidarSpec:
    """A multi-beam spinning LiDAR's fixed parameters.

    Attributes:
        name: sensor model.
        elevations_deg: ``(n_lasers,)`` elevation of laser ID 0..n−1 (firing order), degrees.
        z_offsets_mm: ``(n_lasers,)`` vertical offset of each laser's origin from the optical
            centre, millimetres, by laser ID.
        laser_step_ns: time between two lasers' firings within a sequence.
        firing_cycle_ns: time between two firing sequences (all lasers once + idle).
        distance_lsb_m: range resolution of the packet's distance field.
        min_range_m, max_range_m: nearest and farthest returns.
        rpm_default, rpm_min, rpm_max: rotation rates, revolutions per minute.
    """

    name: str
    elevations_deg: tuple[int, ...]
    z_offsets_mm: tuple[float, ...]
    laser_step_ns: int
    firing_cycle_ns: int
    distance_lsb_m: float
    min_range_m: float
    max_range_m: float
    rpm_default: float
    rpm_min: float
    rpm_max: float

    def __post_init__(self) -> None:
        if len(self.z_offsets_mm) != len(self.elevations_deg):
            raise ValueError(f"{self.name}: one z offset per laser expected")
        if len(set(self.elevations_deg)) != len(self.elevations_deg):
            raise ValueError(f"{self.name}: laser elevations must be distinct")

    @property
    def n_lasers(self) -> int:
        return len(self.elevations_deg)

    @property
    def laser_of_ring(self) -> tuple[int, ...]:
        """Laser ID of each ring (rings in ascending elevation)."""
        return tuple(sorted(range(self.n_lasers), key=lambda i: self.elevations_deg[i]))

    @property
    def ring_of_laser(self) -> tuple[int, ...]:
        """Ring of each laser ID."""
        order = self.laser_of_ring
        return tuple(order.index(i) for i in range(self.n_lasers))

    @property
    def ring_elevations_deg(self) -> tuple[int, ...]:
        """Elevation of ring 0..n−1 (ascending), degrees."""
        return tuple(sorted(self.elevations_deg))

    @property
    def beam_spacing_deg(self) -> float:
        """Mean elevation step between adjacent rings (VLP-16: 2°; the completion's gap prior)."""
        e = self.ring_elevations_deg
        return (e[-1] - e[0]) / (len(e) - 1)

    @property
    def firing_cycle_s(self) -> float:
        return self.firing_cycle_ns / 1e9

    @property
    def laser_step_s(self) -> float:
        return self.laser_step_ns / 1e9


#: Velodyne VLP-16 (Puck), module docstring for the sources.
VLP16 = LidarSpec(
    name="VLP-16",
    elevations_deg=(-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15),
    z_offsets_mm=(
        11.2,
        -0.7,
        9.7,
        -2.2,
        8.1,
        -3.7,
        6.6,
        -5.1,
        5.1,
        -6.6,
        3.7,
        -8.1,
        2.2,
        -9.7,
        0.7,
        -11.2,
    ),
    laser_step_ns=2_304,
    firing_cycle_ns=55_296,
    distance_lsb_m=0.002,
    min_range_m=0.9,
    max_range_m=100.0,
    rpm_default=600.0,
    rpm_min=300.0,
    rpm_max=1200.0,
)

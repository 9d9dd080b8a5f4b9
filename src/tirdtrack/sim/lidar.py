"""Velodyne VLP-16 model: laser table, firing schedule, sector ray grids and point generation.

Facts (the one spec :data:`tirdtrack.core.lidar.VLP16`; lidar-and-sensors.md §1.1, VLP-16 manual
Table 9-1 and §9.5): 16 lasers fired in the "hopping" order of :data:`ELEVATIONS_DEG`, one laser
every 2.304 µs, a firing sequence every 55.296 µs (16 firings + 18.432 µs idle); the head turns
clockwise seen from above at ``rpm/60`` Hz, so consecutive sequences are ``360°·f·55.296 µs``
apart (0.199° at 600 rpm), and each laser's precise azimuth is interpolated by its firing offset.
``ring`` follows velodyne-decoder 3.x: ring 0 = −15°, ring 15 = +15°. Each laser sits
``Z_OFFSETS_MM`` above or below the optical centre.

Azimuth ``α`` is measured clockwise from the sensor's +x (forward) axis: a ray with elevation
``e`` has direction ``(cos e cos α, −cos e sin α, sin e)`` in the LiDAR frame (x forward, y left,
z up). A sweep starts at ``cut_deg`` (behind the sensor, like the ROS driver's cut angle) and is
split into 60° sectors, the default cut (210°) putting one sector at −30…+30°, i.e. over a
50° camera; a sector is the unit of ray casting, of people posing (people are posed at the
sector's mid time, at most 8.3 ms off at 600 rpm, i.e. 1.3 cm at walking speed) and of the
random streams, so the same sector comes out identical whether the full sweep or only the
camera's field of view is cast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tirdtrack.core.lidar import VLP16

__all__ = [
    "ELEVATIONS_DEG",
    "FIRING_CYCLE_NS",
    "LASER_STEP_NS",
    "POINT_DTYPE",
    "RAW_POINT_DTYPE",
    "RING_OF_LASER",
    "Z_OFFSETS_MM",
    "Vlp16",
]

# The sensor's facts live in core (one spec shared with the pcap decoder); the names below are
# this module's long-standing aliases of it.
ELEVATIONS_DEG = VLP16.elevations_deg
Z_OFFSETS_MM = VLP16.z_offsets_mm
RING_OF_LASER = VLP16.ring_of_laser
#: Laser ID of each ring (ring = rows of the sector grids, ascending elevation).
LASER_OF_RING = VLP16.laser_of_ring
FIRING_CYCLE_NS = VLP16.firing_cycle_ns
LASER_STEP_NS = VLP16.laser_step_ns
SECTOR_DEG = 60.0
N_SECTORS = int(360 / SECTOR_DEG)

#: A point as written to raw sweep files: POINT_DTYPE plus ``time``, seconds after the sweep
#: stamp (the per-point time field ``tirdtrack.io.pointcloud`` reads).
RAW_POINT_DTYPE = np.dtype(
    [
        ("x", "<f4"),
        ("y", "<f4"),
        ("z", "<f4"),
        ("intensity", "<f4"),
        ("ring", "<u2"),
        ("time", "<f8"),
        ("t_ns", "<i8"),
        ("label", "<i2"),
    ]
)
#: One point of a sweep: LiDAR frame metres at its firing time, calibrated reflectivity (0–255),
#: ring, absolute firing time (ns), and the simulator's label (−1 static, 0 target, k person k).
POINT_DTYPE = np.dtype(
    [
        ("x", "<f4"),
        ("y", "<f4"),
        ("z", "<f4"),
        ("intensity", "<f4"),
        ("ring", "<u2"),
        ("t_ns", "<i8"),
        ("label", "<i2"),
    ]
)


@dataclass(frozen=True)
class Vlp16:
    """VLP-16 parameters (defaults: 600 rpm, strongest return).

    Attributes:
        rpm: rotation rate; 600 rpm = 10 Hz, 0.2° azimuth step.
        range_noise_m: 1σ range noise (±3 cm typical accuracy ≈ 2σ).
        min_range_m, max_range_m: no returns outside (blind zone under ~0.9 m).
        dropout: base probability a return is lost (materials add their own).
        cut_deg: azimuth at which a sweep starts.
        t0_ns: time at which sweep 0 starts (sets the phase relative to the camera).
    """

    rpm: float = VLP16.rpm_default
    range_noise_m: float = 0.015
    min_range_m: float = VLP16.min_range_m
    max_range_m: float = VLP16.max_range_m
    dropout: float = 0.01
    distance_lsb_m: float = VLP16.distance_lsb_m
    cut_deg: float = 210.0
    t0_ns: int = 0

    @property
    def rotation_hz(self) -> float:
        return self.rpm / 60.0

    @property
    def sweep_ns(self) -> float:
        return 1e9 / self.rotation_hz

    @property
    def firings_per_sweep(self) -> float:
        return self.sweep_ns / FIRING_CYCLE_NS

    @property
    def azimuth_step_deg(self) -> float:
        return 360.0 * self.rotation_hz * FIRING_CYCLE_NS * 1e-9

    def sector_firings(self, sweep: int, sector: int) -> tuple[int, int]:
        """Global firing-sequence indices ``[k0, k1)`` of ``sector`` (0..11) of ``sweep``."""
        P = self.firings_per_sweep
        # A firing belongs to the sector its start azimuth falls in; ceil keeps sectors disjoint.
        k0 = int(np.ceil((sweep + sector / N_SECTORS) * P - 1e-9))
        k1 = int(np.ceil((sweep + (sector + 1) / N_SECTORS) * P - 1e-9))
        return k0, k1

    def sector_mid_ns(self, sweep: int, sector: int) -> float:
        return self.t0_ns + (sweep + (sector + 0.5) / N_SECTORS) * self.sweep_ns

    def sector_of_azimuth(self, azimuth_deg: np.ndarray) -> np.ndarray:
        return (np.mod(np.asarray(azimuth_deg) - self.cut_deg, 360.0) // SECTOR_DEG).astype(int)

    def firing_grid(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """Times ``(16, n)`` int64 ns and azimuths ``(16, n)`` float64 degrees of firings k0..k1.

        Rows are rings (ascending elevation); row ``r`` is laser ``LASER_OF_RING[r]``.
        """
        k = np.arange(k0, k1, dtype=np.int64)
        laser = np.asarray(LASER_OF_RING, dtype=np.int64)[:, None]
        t_ns = self.t0_ns + k[None, :] * FIRING_CYCLE_NS + laser * LASER_STEP_NS
        az = self.cut_deg + 360.0 * self.rotation_hz * (t_ns - self.t0_ns) * 1e-9
        return t_ns, np.mod(az, 360.0)

    @staticmethod
    def ring_elevations_rad() -> np.ndarray:
        return np.deg2rad(np.sort(np.asarray(ELEVATIONS_DEG, dtype=np.float64)))

    @staticmethod
    def ring_z_offsets_m() -> np.ndarray:
        return np.asarray(Z_OFFSETS_MM, dtype=np.float64)[list(LASER_OF_RING)] * 1e-3

    def directions(self, azimuth_deg: np.ndarray) -> np.ndarray:
        """Unit directions ``(16, n, 3)`` in the LiDAR frame for a ``(16, n)`` azimuth grid."""
        e = self.ring_elevations_rad()[:, None]
        a = np.deg2rad(azimuth_deg)
        ce = np.cos(e)
        return np.stack([ce * np.cos(a), -ce * np.sin(a), np.broadcast_to(np.sin(e), a.shape)], -1)

    def measure(
        self,
        true_range_m: np.ndarray,
        reflectivity: np.ndarray,
        material_dropout: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Noisy, quantised ranges, intensities and the mask of returns kept.

        All arrays are ``(16, n)``; ``true_range_m`` is ``inf`` where a ray hit nothing.
        """
        shape = true_range_m.shape
        noise = rng.standard_normal(shape) * self.range_noise_m
        u_drop = rng.random(shape)
        u_int = rng.random(shape)
        # The sensor reports range in 2 mm steps (uint16 × 2 mm in the packet).
        r = np.rint((true_range_m + noise) / self.distance_lsb_m) * self.distance_lsb_m
        keep = (
            np.isfinite(true_range_m)
            & (r >= self.min_range_m)
            & (r <= self.max_range_m)
            & (u_drop >= self.dropout + material_dropout)
        )
        intensity = np.clip(reflectivity * 100.0 * (0.85 + 0.3 * u_int), 0, 255)
        return r, intensity, keep

"""A sensor head held in the hand: slow sway, tremor and the carrier's gait (SIM_VERSION 5).

A handheld thermal camera, or a handheld SLAM rig with camera and LiDAR on one plate, is never
still. Three motions are modelled, each a sum of sinusoids with frequencies and phases drawn once
per sequence (:attr:`Handheld.seed`), so the head pose is a smooth, deterministic function of
time that every sensor (camera frames, the bolometer's lag, each LiDAR firing, the odometry)
samples alike:

- **sway**: the arm's slow drift, 0.15–1.2 Hz, a few tenths of a degree to two degrees about
  each axis (yaw, pitch, roll);
- **tremor**: physiological hand tremor, 6–12 Hz, under a fifth of a degree;
- **gait**, scaled by how fast the carrier walks (0 standing, 1 from 1 m/s): the vertical bob at
  the step rate with a small nod, and the left-right roll and sideways sway at half of it (one
  period per stride of two steps).

The motion is a transform of the head relative to its nominal mounting, pivoting about the
camera's optical centre: ``T_base_head(t) = [R_h(t) | (0, dy(t), h + dz(t))]`` in the base's axes
(x forward, y left, z up). Camera and LiDAR are fixed to the head, so their relative pose (the
calibration) stays exact.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["Handheld", "euler_zyx", "gait_factor"]

#: walking speed (m/s) from which the gait is at full strength
_FULL_GAIT_MPS = 1.0


@dataclass(frozen=True)
class Handheld:
    """Parameters of one sequence's hand motion (angles in degrees, lengths in metres).

    Attributes:
        sway_yaw_deg, sway_pitch_deg, sway_roll_deg: amplitude of the slow sway per axis.
        tremor_deg: amplitude of the tremor (each axis).
        bob_m: vertical bob at full gait (half the peak-to-peak travel).
        step_hz: step rate of the carrier (a stride is two steps).
        seed: draws the frequencies and phases.
    """

    sway_yaw_deg: float = 0.8
    sway_pitch_deg: float = 0.6
    sway_roll_deg: float = 0.5
    tremor_deg: float = 0.08
    bob_m: float = 0.02
    step_hz: float = 1.8
    seed: int = 0

    def __post_init__(self) -> None:
        vals = (self.sway_yaw_deg, self.sway_pitch_deg, self.sway_roll_deg, self.tremor_deg)
        if not all(np.isfinite(v) and 0.0 <= v <= 10.0 for v in vals):
            raise ValueError(f"handheld: angles must be within 0–10°, got {vals}")
        if not (np.isfinite(self.bob_m) and 0.0 <= self.bob_m <= 0.2):
            raise ValueError(f"handheld: bob_m must be within 0–0.2 m, got {self.bob_m}")
        if not (np.isfinite(self.step_hz) and 0.5 <= self.step_hz <= 4.0):
            raise ValueError(f"handheld: step_hz must be within 0.5–4 Hz, got {self.step_hz}")

    @cached_property
    def _waves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sway and tremor sinusoids: ``(3, 5)`` amplitudes (rad), frequencies (Hz) and phases
        per axis (yaw, pitch, roll), and ``(2,)`` gait phases (step, stride)."""
        g = np.random.default_rng([int(self.seed), 55])
        sway = np.deg2rad([self.sway_yaw_deg, self.sway_pitch_deg, self.sway_roll_deg])
        trem = np.deg2rad(self.tremor_deg)
        # Three sway components of falling weight (incommensurate, so the drift never repeats
        # within a sequence) and two tremor components per axis.
        amp = np.concatenate(
            [sway[:, None] * np.array([0.6, 0.3, 0.15]), np.full((3, 2), trem) * [0.7, 0.4]], 1
        )
        freq = np.concatenate([g.uniform(0.15, 1.2, (3, 3)), g.uniform(6.0, 12.0, (3, 2))], 1)
        phase = g.uniform(0.0, 2 * np.pi, (3, 5))
        return amp, freq, phase, g.uniform(0.0, 2 * np.pi, 2)

    def offsets(
        self, t_s: np.ndarray | float, gait: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """The head's rotation and displacement from its nominal mounting at times ``t_s``.

        Args:
            t_s: ``(n,)`` (or scalar) times, seconds.
            gait: ``(n,)`` (or scalar) gait strength in ``[0, 1]`` (:func:`gait_factor`).

        Returns:
            ``R``: ``(n, 3, 3)`` float64 rotations in the base's axes (``rot_z(yaw) ·
            rot_y(pitch) · rot_x(roll)``, pitch > 0 tilting the view down); ``d``: ``(n, 3)``
            float64 displacement of the optical centre (base axes, metres).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        gw = np.broadcast_to(np.asarray(gait, dtype=np.float64), t.shape)
        amp, freq, phase, gph = self._waves
        ang = np.sum(amp * np.sin(2 * np.pi * freq * t[:, None, None] + phase), axis=-1)
        step = np.sin(2 * np.pi * self.step_hz * t + gph[0])
        stride = np.sin(np.pi * self.step_hz * t + gph[1])
        # The gait: a nod with the bob (0.35° per 2 cm), the roll and the sideways sway of the
        # stride (0.4° and 1.5 cm at full gait).
        ang[:, 1] += gw * np.deg2rad(0.35 * self.bob_m / 0.02) * step
        ang[:, 2] += gw * np.deg2rad(0.4) * stride
        d = np.zeros((len(t), 3))
        d[:, 1] = gw * 0.015 * stride
        d[:, 2] = gw * self.bob_m * step
        return euler_zyx(ang[:, 0], ang[:, 1], ang[:, 2]), d

    def to_dict(self) -> dict[str, float]:
        return {
            "sway_yaw_deg": self.sway_yaw_deg,
            "sway_pitch_deg": self.sway_pitch_deg,
            "sway_roll_deg": self.sway_roll_deg,
            "tremor_deg": self.tremor_deg,
            "bob_m": self.bob_m,
            "step_hz": self.step_hz,
            "seed": int(self.seed),
        }


def euler_zyx(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """``(n, 3, 3)`` rotations ``rot_z(yaw) · rot_y(pitch) · rot_x(roll)`` (radians, vectorised)."""
    cz, sz = np.cos(yaw), np.sin(yaw)
    cy, sy = np.cos(pitch), np.sin(pitch)
    cx, sx = np.cos(roll), np.sin(roll)
    R = np.empty((len(yaw), 3, 3))
    R[:, 0, 0] = cz * cy
    R[:, 0, 1] = cz * sy * sx - sz * cx
    R[:, 0, 2] = cz * sy * cx + sz * sx
    R[:, 1, 0] = sz * cy
    R[:, 1, 1] = sz * sy * sx + cz * cx
    R[:, 1, 2] = sz * sy * cx - cz * sx
    R[:, 2, 0] = -sy
    R[:, 2, 1] = cy * sx
    R[:, 2, 2] = cy * cx
    return R


def gait_factor(
    xy_at: Callable[[np.ndarray], np.ndarray], t_s: np.ndarray, dt_s: float = 0.04
) -> np.ndarray:
    """Gait strength ``(n,)`` in ``[0, 1]``: the carrier's speed (central difference of its
    floor position ``xy_at(t) → (n, 2)`` over ``dt_s``) over 1 m/s, clipped."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    v = np.linalg.norm(xy_at(t + dt_s / 2) - xy_at(t - dt_s / 2), axis=-1) / dt_s
    return np.clip(v / _FULL_GAIT_MPS, 0.0, 1.0)

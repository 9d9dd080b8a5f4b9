"""Fog, rain and smoke between the sensors and the scene (SIM_VERSION 6).

The atmosphere is a homogeneous medium with an extinction coefficient per band. Its effects:

- **Thermal (7.5–14 µm).** A ray of length ``r`` passes ``τ = e^{−β_ir·r}`` of the scene's
  radiance and adds the medium's own emission at the air temperature:
  ``L' = τ·L + (1 − τ)·L_b(T_air)``. Contrast fades with range, and the sky becomes the fog.
- **LiDAR (905 nm).** In fog, extinction from the visible to the near infrared is nearly
  independent of wavelength (Pierce, Ramaprasad & Eisenberg, *Optical attenuation in fog and
  clouds*, Proc. SPIE 4530, 2001: ``Γ = κ / V`` dB/km with the visual range ``V`` in km and
  ``8.5 < κ < 17``). The 17 dB end is Koschmieder's ``β = 3.912 / V`` (2 % contrast threshold),
  used here for the visible and the LiDAR's band alike. The echo travels both ways.
  - A return is detected while ``ρ·e^{−2βr} / r² ≥ ρ_ref / R_max²``: the clear-air VLP-16
    reaches ``R_max`` = 100 m on a 10 % target, so in fog its reach shrinks with the target's
    reflectivity ρ.
  - Its intensity falls by ``e^{−2βr}``.
  - The droplets also echo: a share of the beams returns from the medium itself within a few
    metres of the sensor (label −1, low intensity). This is the "fog halo" of real LiDARs in fog.
- **Temperatures.** Fog and rain come with overcast skies and wet surfaces. The scenario
  compresses the scene's temperature offsets from the air (:func:`damp_scene`) and wets the
  people's clothing.

What is uncited: the LWIR-to-visible extinction ratio (``ir_ratio``). It is drawn per sequence
(radiation fog's small droplets pass the LWIR better than advection fog's large ones; smoke's
sub-micron particles barely touch it). Note that Hagen (*The influence of natural and artificial
fogs on visible and infrared imaging*, Proc. SPIE 10765, 2018) finds natural fog droplets large
enough that thermal imaging in heavy fog disappoints. He also finds the low thermal contrast of
foggy scenes responsible, which is why the temperatures are damped as well. The near-sensor echo
share (``backscatter``) is a modelling choice too.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["KINDS", "Weather", "damp_scene"]

#: weather kinds with a medium (``clear``: none)
KINDS = ("clear", "fog", "rain", "smoke")
#: Koschmieder's constant: −ln(0.02), the 2 % contrast threshold of the visual range
_KOSCHMIEDER = 3.912
#: clear-air reach of the VLP-16 on a 10 % target (its data sheet's 100 m)
_REF_REFLECTIVITY, _REF_RANGE_M = 0.10, 100.0


@dataclass(frozen=True)
class Weather:
    """The medium of one sequence.

    Attributes:
        kind: ``clear``, ``fog``, ``rain`` or ``smoke``.
        visibility_m: meteorological visual range (fog: below 1 km), metres; ``inf`` if clear.
        ir_ratio: LWIR extinction over visible extinction.
        backscatter: share of LiDAR beams echoed by the medium near the sensor at the
            reference visibility of 50 m (scaled by ``50 / visibility_m``, at most 0.3).
    """

    kind: str = "clear"
    visibility_m: float = float("inf")
    ir_ratio: float = 0.5
    backscatter: float = 0.04

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"weather kind {self.kind!r}: expected one of {', '.join(KINDS)}")
        if not (self.visibility_m > 0) or (
            self.kind != "clear" and not np.isfinite(self.visibility_m)
        ):
            raise ValueError(
                f"weather {self.kind}: visibility_m must be > 0 and finite, got {self.visibility_m}"
            )
        if not (0.0 <= self.ir_ratio <= 2.0 and 0.0 <= self.backscatter <= 0.3):
            raise ValueError(
                f"weather: ir_ratio must be within 0–2 and backscatter 0–0.3, got "
                f"{self.ir_ratio}, {self.backscatter}"
            )

    @property
    def active(self) -> bool:
        return self.kind != "clear"

    @property
    def beta_vis(self) -> float:
        """Extinction coefficient (1/m) of the visible and of the LiDAR's 905 nm."""
        return _KOSCHMIEDER / self.visibility_m if self.active else 0.0

    @property
    def beta_ir(self) -> float:
        """Extinction coefficient (1/m) in the thermal camera's band."""
        return self.beta_vis * self.ir_ratio

    def thermal(self, L: np.ndarray, range_m: np.ndarray, L_air: float) -> np.ndarray:
        """Radiance ``L`` (any shape, float32) seen through ``range_m`` of the medium.

        ``range_m`` is the ray length; 0 or ``inf`` (nothing hit: the sky) sees only the medium.
        """
        r = np.where(range_m > 0, range_m, np.inf).astype(np.float32)
        tau = np.exp(np.float32(-self.beta_ir) * r)
        return (tau * L + (1 - tau) * np.float32(L_air)).astype(np.float32)

    def lidar(
        self,
        range_m: np.ndarray,
        reflectivity: np.ndarray,
        keep: np.ndarray,
        intensity: np.ndarray,
        rng: np.random.Generator,
        min_range_m: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The medium's effect on one batch of LiDAR beams (arrays of one shape).

        Args:
            range_m: measured ranges (``inf``/any where nothing was hit); reflectivity: 0..1;
            keep: returns kept by the sensor; intensity: their intensities.
            rng: this batch's generator; min_range_m: the sensor's blind zone.

        Returns:
            ``(range_m, intensity, keep, medium)``: updated copies and the mask of beams now
            echoed by the medium itself.
        """
        b = self.beta_vis
        r = np.where(np.isfinite(range_m), range_m, 0.0)
        two_way = np.exp(-2.0 * b * r)
        with np.errstate(divide="ignore"):
            signal = reflectivity * two_way / np.maximum(r, 1e-3) ** 2
        keep = keep & (signal >= _REF_REFLECTIVITY / _REF_RANGE_M**2)
        intensity = intensity * two_way
        # Echoes of the droplets: near the sensor (exponential in range with the medium's own
        # scale, but at most 8 m), in front of whatever the beam would have hit.
        share = min(self.backscatter * 50.0 / self.visibility_m, 0.3)
        u = rng.random(range_m.shape)
        r_med = min_range_m + rng.exponential(min(1.0 / (2.0 * b), 8.0), range_m.shape)
        medium = (u < share) & (r_med < 8.0) & (~keep | (r_med < range_m))
        out_r = np.where(medium, np.round(r_med / 0.002) * 0.002, range_m)
        out_i = np.where(medium, 1.0 + 4.0 * rng.random(range_m.shape), intensity)
        return out_r, out_i, keep | medium, medium

    def to_dict(self) -> dict[str, float | str]:
        return {
            "kind": self.kind,
            "visibility_m": self.visibility_m,
            "ir_ratio": self.ir_ratio,
            "backscatter": self.backscatter,
        }


def damp_scene(scene, keep: float, sky_offset_k: float) -> None:
    """Wet, overcast surfaces: every static temperature offset from the air scaled by ``keep``
    (0..1), and the sky an overcast ``sky_offset_k`` below the air (in place)."""
    a = scene.ambient_c

    def damp(m):
        if m.emits_light or m.heat_source:
            return m  # heated from inside (engines, lamps, radiators): stays warm
        if m.sky:
            return replace(
                m, temp_c=a - sky_offset_k, temp_min_c=a - sky_offset_k - 2.0, grad_k_per_m=0.0
            )
        return replace(
            m,
            temp_c=a + keep * (m.temp_c - a),
            grad_k_per_m=keep * m.grad_k_per_m,
            texture_k=keep * m.texture_k,
            fine_k=keep * m.fine_k,
        )

    scene.room_materials = tuple(damp(m) for m in scene.room_materials)
    scene.objects = [(p, damp(m)) for p, m in scene.objects]
    scene.reflected_c = a - 0.5 * sky_offset_k
    scene._tables = None

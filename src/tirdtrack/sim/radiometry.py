"""Thermal radiometry and the microbolometer model: temperature → radiance → raw counts → AGC.

Scene radiance per pixel is ``L = ε·L_b(T) + (1 − ε)·L_b(T_refl)``: emitted plus the reflected
ambient (an opaque grey body, Kirchhoff ``ρ = 1 − ε``), with ``L_b`` the blackbody radiance
integrated over the 7.5–14 µm band of the paper's camera (Planck's law, tabulated once).

The sensor then applies, in radiance (where optics act): a Gaussian point-spread function and a
radial vignetting gain; the result is converted back to the *apparent* (brightness) temperature,
where the detector's residual fixed-pattern offsets (per pixel and per column, after the camera's
shutter non-uniformity correction) and temporal noise at the NETD are added. Raw counts follow the
radiometric "TLinear" convention of FLIR Lepton/Boson cores — counts are the apparent temperature
in centikelvin — so ``temp_c = counts · 0.01 − 273.15`` holds exactly (a documented linearisation;
the Pocket2's own raw counts are not published, lidar-and-sensors.md §1.2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from tirdtrack.core.sequence import TirEncoding

__all__ = [
    "COUNTS_TO_C_GAIN",
    "COUNTS_TO_C_OFFSET",
    "AgcState",
    "ThermalSensor",
    "band_radiance",
    "radiance_to_temp_c",
    "scene_radiance",
    "tir_encoding",
]

COUNTS_TO_C_GAIN = 0.01
COUNTS_TO_C_OFFSET = -273.15
_C1 = 1.191042972e-16  # 2hc², W·m²/sr
_C2 = 1.438776877e-2  # hc/k, m·K
_T_MIN_C, _T_MAX_C, _T_STEP = -60.0, 400.0, 0.02


@lru_cache(maxsize=4)
def _lut(band_um: tuple[float, float] = (7.5, 14.0)) -> tuple[np.ndarray, np.ndarray]:
    temps_c = np.arange(_T_MIN_C, _T_MAX_C + _T_STEP, _T_STEP)
    # 241 wavelengths (25 nm steps): the trapezoid error is far below the NETD at every T.
    lam = np.linspace(band_um[0], band_um[1], 241) * 1e-6
    c1_lam5 = _C1 / lam**5
    radiance = np.empty(len(temps_c))
    # 512 temperatures at a time: the (T, λ) blocks stay in cache (0.24 → 0.09 s at start-up,
    # the same numbers bit for bit: every row is computed and integrated as before).
    for i in range(0, len(temps_c), 512):
        T = temps_c[i : i + 512, None] + 273.15
        spectral = c1_lam5 / np.expm1(_C2 / (lam * T))
        radiance[i : i + 512] = np.trapezoid(spectral, lam, axis=1)
    return temps_c.astype(np.float64), radiance


def band_radiance(temp_c: np.ndarray | float) -> np.ndarray:
    """Blackbody radiance in the 7.5–14 µm band, W/(m²·sr), for temperatures in °C."""
    temps, rad = _lut()
    return np.interp(np.asarray(temp_c, dtype=np.float64), temps, rad).astype(np.float32)


@lru_cache(maxsize=4)
def _inverse_lut(n: int = 1 << 16) -> tuple[float, float, np.ndarray]:
    temps, rad = _lut()
    grid = np.linspace(rad[0], rad[-1], n)
    table = np.interp(grid, rad, temps).astype(np.float32)
    return float(rad[0]), float((n - 1) / (rad[-1] - rad[0])), table


def radiance_to_temp_c(radiance: np.ndarray) -> np.ndarray:
    """Inverse of :func:`band_radiance`: the brightness temperature (°C) of a band radiance.

    A table uniform in radiance is indexed directly (no search): per pixel this is a handful of
    operations, and with 65,536 entries the interpolation error stays below 0.1 mK.
    """
    L0, inv_step, table = _inverse_lut()
    # float32 keeps 0.004 of a table step at the top of the range: far below 0.1 mK.
    x = (np.asarray(radiance, dtype=np.float32) - np.float32(L0)) * np.float32(inv_step)
    x = np.clip(x, 0, len(table) - 1.001)
    i = x.astype(np.int32)
    f = x - i
    lo = table[i]
    return lo + f * (table[i + 1] - lo)


def scene_radiance(
    temp_c: np.ndarray | float, emissivity: np.ndarray | float, reflected_c: float
) -> np.ndarray:
    """``ε·L_b(T) + (1 − ε)·L_b(T_refl)`` (float32, W/(m²·sr))."""
    eps = np.asarray(emissivity, dtype=np.float32)
    return eps * band_radiance(temp_c) + (1 - eps) * band_radiance(reflected_c)


def tir_encoding() -> TirEncoding:
    """The encoding the simulator's raw frames declare in ``meta.json``."""
    return TirEncoding(16, "raw", COUNTS_TO_C_GAIN, COUNTS_TO_C_OFFSET)


@dataclass(frozen=True)
class ThermalSensor:
    """Microbolometer model (defaults: a Pocket2-class 256×192 VOx core, §1.2 of the reference).

    Attributes:
        netd_k: temporal noise, 1σ, kelvin (NETD < 40 mK).
        fpn_pixel_k, fpn_column_k: residual fixed-pattern offsets, 1σ, kelvin.
        psf_sigma_px: Gaussian optics blur, pixels.
        vignetting: relative radiance loss at the image corners (``1 − a·r²``, r = 1 at a corner).
        psf_tail, psf_tail_sigma_px: share and width of the point-spread function's wide tail
            (scatter in the germanium optics: the glow around hot objects).
        fpn_shading_k: 1σ of the residual low-frequency shading (a smooth, sequence-fixed
            offset field left over after the shutter correction), kelvin.
        time_constant_ms: the bolometer's thermal time constant: moving things smear along
            their motion over it (``sim.motion_blur``); 0 turns the lag off.
    """

    netd_k: float = 0.04
    fpn_pixel_k: float = 0.03
    fpn_column_k: float = 0.02
    psf_sigma_px: float = 0.7
    vignetting: float = 0.015
    psf_tail: float = 0.0
    psf_tail_sigma_px: float = 6.0
    fpn_shading_k: float = 0.0
    time_constant_ms: float = 10.0

    def fixed_pattern(self, height: int, width: int, rng: np.random.Generator) -> np.ndarray:
        """``(H, W)`` float32 kelvin offsets, drawn once per sequence (the camera's FPN)."""
        pix = rng.standard_normal((height, width), dtype=np.float32) * np.float32(self.fpn_pixel_k)
        # Bolometer arrays are read out per column, so residual offsets have a column stripe.
        col = rng.standard_normal((1, width), dtype=np.float32) * np.float32(self.fpn_column_k)
        out = pix + col
        if self.fpn_shading_k > 0:
            coarse = rng.standard_normal((4, 5)).astype(np.float32)
            smooth = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
            out += smooth * np.float32(self.fpn_shading_k / max(float(smooth.std()), 1e-6))
        return out

    def vignetting_gain(self, height: int, width: int) -> np.ndarray:
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        r2 = ((xx - (width - 1) / 2) ** 2 + (yy - (height - 1) / 2) ** 2) / (
            ((width - 1) / 2) ** 2 + ((height - 1) / 2) ** 2
        )
        return (1 - np.float32(self.vignetting) * r2).astype(np.float32)

    def counts(
        self,
        radiance: np.ndarray,
        fpn_k: np.ndarray,
        vignetting_gain: np.ndarray,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """Scene radiance ``(H, W)`` → raw counts ``(H, W)`` uint16 (centikelvin, TLinear)."""
        # Optics blur and vignetting act on the photon flux, so on radiance, not on temperature:
        # a hot face next to a cool wall blurs towards the mean radiance, not the mean °C.
        L = cv2.GaussianBlur(radiance, (0, 0), self.psf_sigma_px, borderType=cv2.BORDER_REFLECT)
        if self.psf_tail > 0:
            wide = cv2.GaussianBlur(
                radiance, (0, 0), self.psf_tail_sigma_px, borderType=cv2.BORDER_REFLECT
            )
            a = np.float32(self.psf_tail)
            L = (1 - a) * L + a * wide
        temp_c = radiance_to_temp_c(L * vignetting_gain)
        # Detector noise is specified as an NETD, i.e. in kelvin at the scene: add it there.
        noise = rng.standard_normal(temp_c.shape, dtype=np.float32) * np.float32(self.netd_k)
        kelvin = temp_c + fpn_k + noise - np.float32(COUNTS_TO_C_OFFSET)
        return np.clip(np.rint(kelvin / np.float32(COUNTS_TO_C_GAIN)), 0, 65535).astype(np.uint16)


class AgcState:
    """The camera's 8-bit video: plateau histogram equalisation, smoothed over time.

    Thermal cores (FLIR's "plateau equalisation", HIKMICRO's AGC) map counts through a clipped
    histogram's cumulative distribution mixed with a linear ramp, so that a few hot objects do not
    squeeze the rest of the scene into a few grey levels. The mapping adapts over frames instead
    of jumping (a person entering the view would otherwise flash the whole image); ``alpha`` is
    the per-frame adaptation rate, ``linear_mix`` the share of the linear ramp.
    """

    def __init__(
        self,
        alpha: float = 0.2,
        plateau: float = 0.02,
        linear_mix: float = 0.3,
        bins: int = 256,
        detail_gain: float = 0.0,
        detail_sigma_px: float = 1.5,
    ) -> None:
        self.alpha, self.plateau, self.linear_mix, self.bins = alpha, plateau, linear_mix, bins
        #: digital detail enhancement (FLIR "DDE", HIKMICRO "detail"): the video's high-pass
        #: is boosted by this gain, sharpening edges and ringing dark around hot objects.
        self.detail_gain, self.detail_sigma_px = detail_gain, detail_sigma_px
        self._edges: np.ndarray | None = None
        self._lut: np.ndarray | None = None

    def __call__(self, counts: np.ndarray) -> np.ndarray:
        """``(H, W)`` uint16 counts → ``(H, W)`` uint8 AGC frame."""
        sample = counts[::2, ::2].astype(np.float32)
        lo, hi = np.percentile(sample, (0.2, 99.8))
        hi = max(float(hi), float(lo) + 50.0)  # ≥ 0.5 K span: a uniform scene must not blow up
        edges = np.linspace(lo, hi, self.bins + 1)
        hist, _ = np.histogram(sample, edges)
        hist = np.minimum(hist, self.plateau * sample.size)
        cdf = np.concatenate([[0.0], np.cumsum(hist)]) / max(hist.sum(), 1)
        lut = 255.0 * ((1 - self.linear_mix) * cdf + self.linear_mix * np.linspace(0, 1, len(cdf)))
        if self._edges is None:
            self._edges, self._lut = edges, lut
        else:
            self._edges = self._edges + self.alpha * (edges - self._edges)
            self._lut = self._lut + self.alpha * (lut - self._lut)
        out = np.interp(counts.astype(np.float32), self._edges, self._lut).astype(np.float32)
        if self.detail_gain > 0:
            base = cv2.GaussianBlur(
                out, (0, 0), self.detail_sigma_px, borderType=cv2.BORDER_REFLECT
            )
            out = out + np.float32(self.detail_gain) * (out - base)
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)

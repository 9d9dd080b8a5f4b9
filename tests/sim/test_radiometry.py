"""Band radiance, emissivity mixing, the counts convention and the AGC."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.radiometry import (
    AgcState,
    ThermalSensor,
    band_radiance,
    radiance_to_temp_c,
    scene_radiance,
    tir_encoding,
)


def test_band_radiance_magnitude_and_round_trip() -> None:
    # 7.5–14 µm holds about 40 % of a 300 K blackbody's σT⁴/π = 146 W/(m²·sr).
    L300 = float(band_radiance(26.85))
    assert 55.0 < L300 < 63.0
    temps = np.array([-20.0, 0.0, 22.5, 34.0, 80.0, 250.0])
    np.testing.assert_allclose(radiance_to_temp_c(band_radiance(temps)), temps, atol=0.02)
    # About 1.6 %/K near room temperature: why a 40 mK NETD is a 0.07 % radiance step.
    slope = (band_radiance(23.0) - band_radiance(21.0)) / 2 / band_radiance(22.0)
    assert 0.014 < slope < 0.019


def test_emissivity_mixes_in_reflected_ambient() -> None:
    assert scene_radiance(30.0, 1.0, 10.0) == pytest.approx(band_radiance(30.0))
    assert scene_radiance(30.0, 0.0, 10.0) == pytest.approx(band_radiance(10.0))
    # A shiny object at room temperature looks like the room: no contrast either way.
    assert radiance_to_temp_c(scene_radiance(21.0, 0.3, 21.0)) == pytest.approx(21.0, abs=0.02)


def test_counts_are_centikelvin_and_noise_is_netd() -> None:
    sensor = ThermalSensor(netd_k=0.04, fpn_pixel_k=0.0, fpn_column_k=0.0, vignetting=0.0)
    h, w = 64, 80
    L = np.full((h, w), band_radiance(30.0), np.float32)
    counts = sensor.counts(
        L, np.zeros((h, w), np.float32), np.ones((h, w), np.float32), np.random.default_rng(0)
    )
    temp = tir_encoding().counts_to_c(counts)
    assert float(temp.mean()) == pytest.approx(30.0, abs=0.005)
    assert float(temp.std()) == pytest.approx(0.04, rel=0.1)
    assert counts.dtype == np.uint16
    assert int(np.median(counts)) == round((30.0 + 273.15) * 100)


def test_vignetting_darkens_corners_only() -> None:
    g = ThermalSensor(vignetting=0.02).vignetting_gain(9, 11)
    assert g[4, 5] == pytest.approx(1.0)
    assert g[0, 0] == pytest.approx(0.98)


def test_agc_spreads_the_scene_and_adapts_smoothly() -> None:
    agc = AgcState(alpha=0.5)
    img = np.tile(np.linspace(29000, 31000, 100).astype(np.uint16), (50, 1))
    out = agc(img)
    assert out.dtype == np.uint8 and out.min() == 0 and out.max() == 255
    hot = img.copy()
    hot[:, :10] = 40000  # a heater enters: the gain moves halfway, not all the way
    out2 = agc(hot)
    assert 0 < out2[0, 50] < out[0, 50]

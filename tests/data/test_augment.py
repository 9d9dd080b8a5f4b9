"""Augmentation: depth stays metric, values stay in range, draws are reproducible."""

from __future__ import annotations

import numpy as np

from tirdtrack.config.schema import AugmentConfig
from tirdtrack.data import augment_depth, augment_rgb, augment_tir, flip_box_xywh_norm


def test_depth_augment_never_invents_returns() -> None:
    rng = np.random.default_rng(0)
    d = np.where(rng.random((40, 50)) < 0.3, rng.uniform(1, 9, (40, 50)), 0).astype(np.float32)
    cfg = AugmentConfig(
        depth_beam_dropout_prob=1.0,
        depth_beam_dropout_frac=0.3,
        depth_range_noise_m=0.05,
        depth_missing_frac=0.2,
    )
    out = augment_depth(d, cfg, np.random.default_rng(1))
    assert out.dtype == np.float32
    assert np.all(out[d == 0] == 0)  # no return stays no return
    kept = (out > 0) & (d > 0)
    # range noise is small and absolute: |Δ| ≤ 5 σ with σ ≤ 0.05 m
    assert np.all(np.abs(out[kept] - d[kept]) < 0.25)
    assert (out > 0).sum() < (d > 0).sum()  # some beams / returns were dropped
    zero_rows = np.all(out == 0, axis=1) & np.any(d > 0, axis=1)
    assert zero_rows.any()


def test_tir_and_rgb_ranges_and_reproducibility() -> None:
    x = np.linspace(0, 1, 64 * 64, dtype=np.float32).reshape(64, 64)
    cfg = AugmentConfig(tir_blur_prob=1.0)
    a = augment_tir(x, cfg, np.random.default_rng(5))
    b = augment_tir(x, cfg, np.random.default_rng(5))
    assert np.array_equal(a, b) and a.min() >= 0 and a.max() <= 1 and a.dtype == np.float32
    rgb = np.full((8, 8, 3), 128, np.uint8)
    g = augment_rgb(rgb, AugmentConfig(grayscale_prob=1.0), np.random.default_rng(2))
    assert g.dtype == np.uint8 and np.all(g[..., 0] == g[..., 1])


def test_flip_box() -> None:
    np.testing.assert_allclose(
        flip_box_xywh_norm(np.array([0.1, 0.2, 0.3, 0.4])), [0.6, 0.2, 0.3, 0.4]
    )

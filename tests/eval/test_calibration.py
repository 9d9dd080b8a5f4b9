"""Presence calibration: PAV by hand, knots, reliability bins and ECE."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.eval.calibration import (
    apply_knots,
    calibration_knots,
    expected_calibration_error,
    isotonic_fit,
    reliability_bins,
)


def test_pav_pools_the_violators_by_hand() -> None:
    # labels by score: 0.1→0, 0.2→1, 0.3→0, 0.4→1, 0.5→1; (0.2, 0.3) violate and pool to 0.5
    x, y, n = isotonic_fit(np.array([0.3, 0.1, 0.5, 0.2, 0.4]), np.array([0, 0, 1, 1, 1]))
    np.testing.assert_allclose(x, [0.1, 0.25, 0.4, 0.5])
    np.testing.assert_allclose(y, [0.0, 0.5, 1.0, 1.0])
    np.testing.assert_array_equal(n, [1, 2, 1, 1])
    # a decreasing run pools to its mean
    x, y, _ = isotonic_fit(np.array([0.1, 0.2, 0.3]), np.array([1, 1, 0]))
    np.testing.assert_allclose(x, [0.2])
    np.testing.assert_allclose(y, [2 / 3])
    with pytest.raises(ValueError, match="3 scores but 2 labels"):
        isotonic_fit(np.zeros(3), np.zeros(2))


def test_ties_stay_in_one_block_and_nan_is_dropped() -> None:
    x, y, _ = isotonic_fit(np.array([0.2, 0.2, np.nan, 0.6]), np.array([0, 1, 1, 1]))
    np.testing.assert_allclose(x, [0.2, 0.6])
    np.testing.assert_allclose(y, [0.5, 1.0])


def test_knots_are_monotone_and_interpolate_the_fit() -> None:
    rng = np.random.default_rng(0)
    s = rng.uniform(0, 1, 2000)
    lab = rng.uniform(0, 1, 2000) < s**2  # P(right | s) = s²
    knots = calibration_knots(s, lab, max_knots=8)
    kx, ky = np.array(knots[0::2]), np.array(knots[1::2])
    assert len(kx) <= 10 and np.all(np.diff(kx) > 0) and np.all(np.diff(ky) >= 0)
    # the thinned curve still follows s² within the sampling noise
    grid = np.linspace(0.0, 1.0, 11)
    assert kx[0] == pytest.approx(s.min(), abs=1e-4) and kx[-1] == pytest.approx(s.max(), abs=1e-4)
    np.testing.assert_allclose(apply_knots(grid, knots), grid**2, atol=0.1)
    assert calibration_knots(np.full(5, 0.3), np.ones(5)) == (0.3, 1.0, 0.3001, 1.0)


def test_reliability_bins_and_ece_by_hand() -> None:
    p = np.array([0.05, 0.15, 0.15, 0.95, 1.0])
    lab = np.array([0, 1, 0, 1, 1])
    mean_p, frac, count = reliability_bins(p, lab, n_bins=10)
    np.testing.assert_allclose(count[[0, 1, 9]], [1, 2, 2])
    np.testing.assert_allclose(frac[[0, 1, 9]], [0.0, 0.5, 1.0])
    assert np.isnan(mean_p[5])
    # |0.05 - 0| * 1 + |0.15 - 0.5| * 2 + |0.975 - 1| * 2, over 5
    assert expected_calibration_error(p, lab) == pytest.approx((0.05 + 0.7 + 0.05) / 5)

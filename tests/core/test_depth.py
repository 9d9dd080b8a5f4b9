"""The one metres ↔ stored-units conversion: exact rounding, ties, saturation, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.depth import (
    DEPTH_RAW_MAX,
    DEPTH_SCALE_M,
    MAX_STORABLE_RANGE_M,
    depth_to_metres,
    depth_to_raw,
)


def test_millimetres_hand_computed() -> None:
    d = np.array([[0.0, 1.0, 2.0004], [2.0006, 65.535, 0.9]], np.float32)
    raw = depth_to_raw(d)
    assert raw.dtype == np.uint16 and raw.shape == (2, 3)
    np.testing.assert_array_equal(raw, [[0, 1000, 2000], [2001, 65535, 900]])
    assert DEPTH_SCALE_M == 0.001 and DEPTH_RAW_MAX == 65535
    assert MAX_STORABLE_RANGE_M <= DEPTH_RAW_MAX * DEPTH_SCALE_M


def test_rounding_is_exact_for_float32_metres() -> None:
    # 17/16 m and 19/16 m are exact float32 values at exactly half a millimetre: ties to even.
    np.testing.assert_array_equal(
        depth_to_raw(np.array([1.0625, 1.1875], np.float32)), [1062, 1188]
    )
    # float32 nearest 9.0565 m is 9.056500434875… m → 9057 mm; rint(d * 1000) in float32 rounds
    # the product to 9056.5 first and gives 9056 (the old encoder of `tirdtrack depth`).
    d = np.array([1091626861], np.uint32).view(np.float32)
    assert float(d[0]) * 1000 == pytest.approx(9056.500434875488)
    assert depth_to_raw(d)[0] == 9057
    assert np.rint(d * 1000.0)[0] == 9056


def test_round_trip_and_other_scales() -> None:
    raw = np.arange(0, 65536, 7, dtype=np.uint16)
    np.testing.assert_array_equal(depth_to_raw(depth_to_metres(raw)), raw)
    assert depth_to_raw(np.array([1.0]), 0.00025)[0] == 4000
    assert depth_to_metres(np.array([[3]], np.uint16), 0.00025)[0, 0] == np.float32(0.00075)


def test_out_of_range_refused_or_saturated() -> None:
    with pytest.raises(ValueError, match=r"reaches 70\.000 m, beyond the 65\.535 m"):
        depth_to_raw(np.array([70.0]))
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="negative or non-finite"):
            depth_to_raw(np.array([bad]))
    np.testing.assert_array_equal(
        depth_to_raw(np.array([70.0, np.inf, 3.0]), saturate=True), [65535, 65535, 3000]
    )
    with pytest.raises(ValueError, match="negative or non-finite"):
        depth_to_raw(np.array([np.nan]), saturate=True)

"""Stored depth: metres ↔ uint16 units (millimetres), the project's one conversion.

Depth is float32 metres in memory and uint16 in units of ``depth_scale_m`` on disk, 0 = no
return (docs/design.md, "Conventions"; docs/dataset-format.md). Every writer of a depth PNG
(sequence folders, ``tirdtrack depth``, the simulator's true depth) encodes with
:func:`depth_to_raw` and every reader decodes with :func:`depth_to_metres`, so the same metres
give the same integers wherever they are stored.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DEPTH_RAW_MAX",
    "DEPTH_SCALE_M",
    "MAX_STORABLE_RANGE_M",
    "depth_to_metres",
    "depth_to_raw",
]

#: Metres per stored unit: millimetres (also KITTI-style tools' and the RGB-D trackers' scale).
DEPTH_SCALE_M = 0.001
#: Largest stored value (uint16).
DEPTH_RAW_MAX = 65535
#: The farthest LiDAR range a stored millimetre depth map may ask for: a round figure below the
#: 65.535 m a uint16 holds.
MAX_STORABLE_RANGE_M = 65.0


def depth_to_raw(
    depth_m: np.ndarray, scale_m: float = DEPTH_SCALE_M, *, saturate: bool = False
) -> np.ndarray:
    """Metres → same-shape uint16 units of ``scale_m`` (0 stays 0 = no return).

    The quotient is rounded to the nearest unit (ties to even) in float64: for float32 metres
    and millimetres that is the correctly rounded value (a float32 times 1000 is exact in float64
    and the division's error is below half an ulp), so no value moves by a float32 rounding.

    Args:
        depth_m: float metres, finite and non-negative.
        scale_m: metres per unit.
        saturate: clip values beyond :data:`DEPTH_RAW_MAX` units (``inf`` included) to it, as a
            dense true-depth image with far walls needs, instead of refusing them.

    Raises:
        ValueError: negative or non-finite values; values beyond the uint16 range unless
            ``saturate``.
    """
    d = np.asarray(depth_m, dtype=np.float64)
    ok = np.isfinite(d) | (saturate & (d == np.inf))
    if not np.all(ok) or d.min(initial=0.0) < 0:
        raise ValueError("has negative or non-finite values (use 0 for no return)")
    raw = np.rint(d / scale_m)
    if saturate:
        raw = np.minimum(raw, DEPTH_RAW_MAX)
    elif raw.max(initial=0.0) > DEPTH_RAW_MAX:
        raise ValueError(
            f"reaches {d.max():.3f} m, beyond the {DEPTH_RAW_MAX * scale_m:.3f} m a uint16 holds "
            f"at depth_scale_m={scale_m}"
        )
    return raw.astype(np.uint16)


def depth_to_metres(raw: np.ndarray, scale_m: float = DEPTH_SCALE_M) -> np.ndarray:
    """uint16 depth in units of ``scale_m`` → same-shape float32 metres (0 stays 0 = no return)."""
    inv = 1.0 / scale_m
    k = round(inv)
    if abs(inv - k) < 1e-9 * inv:
        # Scale 1/k (mm: k = 1000): float32 division by k is correctly rounded, so each value is
        # the float32 nearest the true metres, and it is ~3x faster than a float64 product.
        return raw.astype(np.float32) / np.float32(k)
    return (raw * scale_m).astype(np.float32)

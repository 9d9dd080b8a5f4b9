"""Target range and bearing from a box and a metric depth image.

A person's box always contains background (between the legs, beside the arms, above the shoulders);
behind a walking person it is often *most* of the LiDAR returns, so the median depth is wrong (KITTI
000000: median 12.2 m, person at ≈8.4 m). We take the **nearest dominant depth mode** instead:

1. keep valid depths in the box, each weighted by a Gaussian centred on the box centre
   (σ = 0.25 w horizontally, 0.35 h vertically) so the torso dominates the limbs and edges;
2. histogram ``log(depth)`` in 4 % bins (constant *relative* resolution: 0.2 m at 5 m, 0.4 m at
   10 m), smooth with ``[1, 2, 1]``;
3. among local maxima whose weight is at least ``min_mode_fraction`` of the largest one and which
   hold at least ``min_support`` points, take the nearest;
4. the surface depth is the weighted median of the points within ±6 % of that mode; ``n_support``
   counts them;
5. the body centre lies behind the visible surface: the depth is increased by
   ``body_half_depth_m`` (default 0.10 m, about half a torso's front-to-back depth), since trackers,
   KITTI labels and the simulator's ``target_xyz_cam`` all refer to the body centre. Pass 0 for
   the distance to the surface (e.g. for collision checks).

The 3D point is the box centre's ray at that depth. Conventions: camera frame x right, y down,
z forward; ``range_m = ‖xyz_cam‖`` (Euclidean); ``bearing_rad = atan2(x, z)``, **positive to the
right** of the optical axis (clockwise seen from above), 0 straight ahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tirdtrack.core.camera import PinholeCamera

__all__ = ["Localization", "localize"]

_LOG_BIN = 0.04
_SUPPORT_REL = 0.06


@dataclass(frozen=True)
class Localization:
    """Where the target is. All ``nan`` (and ``n_support = 0``) when the box holds no usable depth.

    ``range_m``: Euclidean distance from the camera centre (m). ``bearing_rad``: ``atan2(x, z)``,
    positive right. ``xyz_cam``: ``(3,)`` float64 camera-frame point (m). ``depth_m``: its z.
    ``n_support``: depth samples that agree with the chosen mode. All refer to the body centre
    (surface + ``body_half_depth_m``).
    """

    range_m: float
    bearing_rad: float
    xyz_cam: np.ndarray
    n_support: int
    depth_m: float

    @property
    def valid(self) -> bool:
        return self.n_support > 0 and math.isfinite(self.range_m)


def _nan_localization() -> Localization:
    return Localization(math.nan, math.nan, np.full(3, np.nan), 0, math.nan)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cw = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cw, 0.5 * cw[-1])])


def localize(
    box_xywh: np.ndarray,
    depth_m: np.ndarray,
    K: np.ndarray | PinholeCamera,
    *,
    min_mode_fraction: float = 0.3,
    min_support: int = 3,
    body_half_depth_m: float = 0.10,
    prior_depth_m: float | None = None,
) -> Localization:
    """Range, bearing and 3D position of the target in ``box_xywh``.

    Args:
        box_xywh: ``(4,)`` x, y, w, h in pixels (design.md convention); ``nan`` → invalid result.
        depth_m: ``(H, W)`` float32 metres, 0 = no return (sparse or completed).
        K: ``(3, 3)`` intrinsics or a :class:`PinholeCamera` (whose distortion is then removed from
            the box centre ray).
        min_mode_fraction: a nearer mode must carry this fraction of the strongest mode's weight.
        min_support: and at least this many samples (rejects stray returns in front of the target).
        body_half_depth_m: added to the surface depth to reach the body centre (step 5).
        prior_depth_m: the target's body-centre depth in the previous frame, if known: among the
            strong modes the one nearest to it (in log depth) is taken instead of the nearest to
            the camera, so a passing occluder in front of a tracked person does not capture the
            estimate. The prior only chooses between modes; the value always comes from the data.

    Returns:
        :class:`Localization`.
    """
    box = np.asarray(box_xywh, dtype=np.float64).reshape(-1)
    if box.shape != (4,):
        raise ValueError(f"localize: box must be (x, y, w, h), got shape {box.shape}")
    depth_m = np.asarray(depth_m)
    if depth_m.ndim != 2:
        raise ValueError(f"localize: depth must be (H, W), got shape {depth_m.shape}")
    if not np.all(np.isfinite(box)) or box[2] <= 0 or box[3] <= 0:
        return _nan_localization()
    H, W = depth_m.shape
    x0, y0, w, h = box
    # Pixel i covers [i, i+1): the box spans columns floor(x) .. ceil(x + w) - 1.
    c0, c1 = max(0, math.floor(x0)), min(W, math.ceil(x0 + w))
    r0, r1 = max(0, math.floor(y0)), min(H, math.ceil(y0 + h))
    if c0 >= c1 or r0 >= r1:
        return _nan_localization()
    patch = depth_m[r0:r1, c0:c1]
    rows, cols = np.nonzero(patch > 0)
    if rows.size == 0:
        return _nan_localization()
    d = patch[rows, cols].astype(np.float64)
    cx_box, cy_box = x0 + 0.5 * w, y0 + 0.5 * h
    du = (cols + c0 + 0.5 - cx_box) / (0.25 * w)
    dv = (rows + r0 + 0.5 - cy_box) / (0.35 * h)
    wts = np.exp(-0.5 * (du * du + dv * dv))
    logd = np.log(d)
    lo = logd.min() - _LOG_BIN
    nbins = int(np.ceil((logd.max() + _LOG_BIN - lo) / _LOG_BIN)) + 1
    idx = np.minimum(((logd - lo) / _LOG_BIN).astype(np.int64), nbins - 1)
    hist_w = np.bincount(idx, weights=wts, minlength=nbins)
    hist_n = np.bincount(idx, minlength=nbins)
    smooth_w = np.convolve(hist_w, [0.25, 0.5, 0.25], mode="same")
    smooth_n = np.convolve(hist_n, [1, 1, 1], mode="same")
    padded = np.concatenate([[-1.0], smooth_w, [-1.0]])
    peaks = np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] > padded[2:]))
    strong = peaks[
        (smooth_w[peaks] >= min_mode_fraction * smooth_w.max()) & (smooth_n[peaks] >= min_support)
    ]
    # Fall back to the strongest peak when nothing passes the support test (tiny far targets).
    if not strong.size:
        peak = int(np.argmax(smooth_w))
    elif prior_depth_m is not None and prior_depth_m > body_half_depth_m:
        prior_bin = (math.log(prior_depth_m - body_half_depth_m) - lo) / _LOG_BIN - 0.5
        peak = int(strong[np.argmin(np.abs(strong - prior_bin))])
    else:
        peak = int(strong[0])
    mode_d = math.exp(lo + (peak + 0.5) * _LOG_BIN)
    sup = np.abs(d - mode_d) <= _SUPPORT_REL * mode_d
    if not sup.any():
        return _nan_localization()
    z = _weighted_median(d[sup], wts[sup]) + body_half_depth_m
    # Ray through the box centre (OpenCV pixel coordinates: centre of pixel i is u = i).
    u, v = cx_box - 0.5, cy_box - 0.5
    if isinstance(K, PinholeCamera):
        xyz = K.unproject(np.array([[u, v]]), np.array([z]))[0]
    else:
        Km = np.asarray(K, dtype=np.float64)
        if Km.shape != (3, 3):
            raise ValueError(f"localize: K must be 3x3, got shape {Km.shape}")
        xyz = np.array([(u - Km[0, 2]) / Km[0, 0] * z, (v - Km[1, 2]) / Km[1, 1] * z, z])
    return Localization(
        range_m=float(np.linalg.norm(xyz)),
        bearing_rad=float(math.atan2(xyz[0], xyz[2])),
        xyz_cam=xyz,
        n_support=int(sup.sum()),
        depth_m=float(z),
    )

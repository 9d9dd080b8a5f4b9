"""The microbolometer's lag: moving things smear along their image motion.

A bolometer pixel reads its membrane's temperature, which follows the scene with a first-order
lag of time constant ``τ`` (8–15 ms for uncooled cores): the value read at ``t`` is
``∫ L(t − s) e^{−s/τ} ds / τ``. For a layer moving in the image at ``v`` pixels per second this is
the layer convolved with a one-sided exponential streak of scale ``ℓ = |v|·τ`` pixels, pointing
back along the motion (a walker at 2 m crossing at 1.5 m/s streaks ≈ 2 px; a robot turning at
1 rad/s smears the whole view by ≈ 3 px).

Two layers are modelled (``apply``): the camera's own rotation, which moves everything by about
the same flow (the flow at the image centre is used; the parallax of translation is left out),
and each person moving relative to the camera, composited over the static scene behind them
(``L' = blur(m·L) + (1 − blur(m))·L_behind``, ``m`` the person's pixels). A layer that moves
less than :data:`MIN_STREAK_PX` is left as it is, so a still scene is untouched.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["MIN_STREAK_PX", "apply", "streak_kernel"]

#: streaks shorter than this (pixels, ``|v|·τ``) are not applied
MIN_STREAK_PX = 0.25


def streak_kernel(dx: float, dy: float) -> np.ndarray:
    """``(K, K)`` float32 correlation kernel (anchor at the centre) of the exponential streak
    whose scale vector is ``(dx, dy)`` pixels (the motion during one time constant).

    Output pixel ``p`` gathers ``L(p + s·(dx, dy)/ℓ)`` with weight ``e^{−s/ℓ}`` for ``s`` in
    ``[0, 3ℓ]`` (bilinear splats at 0.25 px steps), normalised to sum 1: what the pixel saw
    ``s/|v|`` seconds ago is what now lies ``s`` pixels further along the motion, so the trail
    stays behind the moving thing.
    """
    ell = float(np.hypot(dx, dy))
    if ell <= 0:
        return np.ones((1, 1), np.float32)
    r = int(np.ceil(3 * ell)) + 1
    k = np.zeros((2 * r + 1, 2 * r + 1), np.float64)
    s = np.arange(0.0, 3 * ell + 1e-9, 0.25)
    w = np.exp(-s / ell)
    x = r + s * dx / ell
    y = r + s * dy / ell
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    for ox, oy, wt in (
        (0, 0, (1 - fx) * (1 - fy)),
        (1, 0, fx * (1 - fy)),
        (0, 1, (1 - fx) * fy),
        (1, 1, fx * fy),
    ):
        np.add.at(k, (y0 + oy, x0 + ox), w * wt)
    return (k / k.sum()).astype(np.float32)


def _blur(img: np.ndarray, d: np.ndarray) -> np.ndarray:
    k = streak_kernel(float(d[0]), float(d[1]))
    # Only the streak's own rows and columns (a line: a few rows or columns of the square),
    # with the anchor kept on the centre tap: the same filter at a fraction of the cost.
    r = k.shape[0] // 2
    rows, cols = np.flatnonzero(k.any(1)), np.flatnonzero(k.any(0))
    r0, r1, c0, c1 = min(rows[0], r), max(rows[-1], r) + 1, min(cols[0], r), max(cols[-1], r) + 1
    return cv2.filter2D(
        img, -1, k[r0:r1, c0:c1], anchor=(r - c0, r - r0), borderType=cv2.BORDER_REFLECT
    )


def apply(
    L: np.ndarray,
    camera_px: np.ndarray,
    layers: list[tuple[np.ndarray, np.ndarray]],
    behind: np.ndarray,
) -> np.ndarray:
    """Radiance ``L`` ``(H, W)`` float32 with the lag applied.

    Args:
        camera_px: ``(2,)`` image motion of the static scene during ``τ`` (camera rotation).
        layers: per moving person, ``(mask (H, W) bool, (2,) motion during τ relative to the
            camera flow)``; people still relative to the camera may be left out.
        behind: ``(H, W)`` float32 radiance of the scene without the people (what a moving
            person uncovers).
    """
    out = L
    for mask, d in layers:
        if np.hypot(*d) < MIN_STREAK_PX or not mask.any():
            continue
        pad = int(np.ceil(3 * np.hypot(*d))) + 2
        rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
        r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + 1 + pad, L.shape[0])
        c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + 1 + pad, L.shape[1])
        m = mask[r0:r1, c0:c1].astype(np.float32)
        sub = out[r0:r1, c0:c1]
        back = np.where(m > 0, behind[r0:r1, c0:c1], sub)
        mb = _blur(m, d)
        new = _blur(m * sub, d) + (1 - mb) * back
        if out is L:
            out = L.copy()
        out[r0:r1, c0:c1] = new
    if np.hypot(*camera_px) >= MIN_STREAK_PX:
        out = _blur(out, camera_px)
    return out

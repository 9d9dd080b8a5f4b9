"""Visible (RGB) rendering of the same scene under a lighting level, for the RGB-D baseline.

Lambertian shading from the ceiling lights plus an ambient term; normals come from the true depth
image (cross product of its back-projected gradients), so every surface type shades alike. The
camera model is a plain auto-exposure sensor: a gain chosen per lighting level, shot and read
noise amplified by that gain, gamma 2.2, 8 bits.

Lighting levels (the darkness experiment of paper-notes.md):

- ``lit``: lights on; ``dim``: lights at 13 %, gain ×4 (noisier);
- ``dark``: lights off, almost no signal, gain ×16: mostly noise, as a visible camera at night;
- ``backlit``: lights dim, the far wall glows as a bright window; exposure follows the window, so
  people in front of it are dark silhouettes.

The RGB image is co-registered to the thermal image (same intrinsics and pose), as the project's
format requires.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from .people import CARRIED, N_PARTS


class _RenderedScene(Protocol):
    """What :func:`render_rgb` reads of the ``Simulator`` (typed structurally, so this module
    does not import the simulator that imports it)."""

    _dirs_cam: np.ndarray
    _ray_len: np.ndarray
    _tables: Any
    spec: Any


__all__ = ["LIGHTING", "render_rgb"]

#: level → (light scale, ambient, exposure gain, read noise σ, window emission)
LIGHTING: dict[str, tuple[float, float, float, float, float]] = {
    "lit": (0.45, 0.15, 1.0, 0.01, 0.0),
    "dim": (0.06, 0.02, 4.0, 0.01, 0.0),
    "dark": (0.0, 0.002, 16.0, 0.004, 0.0),
    "backlit": (0.06, 0.01, 0.8, 0.01, 2.0),
}


def _normals(points: np.ndarray) -> np.ndarray:
    du = np.gradient(points, axis=1)
    dv = np.gradient(points, axis=0)
    n = np.cross(dv, du)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-9)
    # Face the camera (the camera looks along +z).
    flip = np.sum(n * points, axis=-1) > 0
    n[flip] *= -1
    return n


def render_rgb(
    sim: _RenderedScene, cam: dict[str, Any], lighting: str, rng: np.random.Generator
) -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB for one rendered camera frame (``Simulator.render_camera``)."""
    if lighting not in LIGHTING:
        raise ValueError(f"rgb lighting {lighting!r}; expected one of {', '.join(LIGHTING)}")
    light_scale, ambient, gain, noise, window = LIGHTING[lighting]
    ids = cam["ids"]
    depth = cam["depth"]
    pts = sim._dirs_cam * depth[..., None]  # camera frame, metres
    n = _normals(pts)
    tab = sim._tables
    static = ids < 1000
    albedo = np.empty((*ids.shape, 3), np.float32)
    albedo[static] = tab["rgb"][ids[static]]
    people_rgb = np.zeros((100 * max(len(sim.spec.scene.people), 1), 3), np.float32)
    for k, p in enumerate(sim.spec.scene.people):
        people_rgb[100 * k : 100 * k + N_PARTS] = p.spec.part_rgb()
        people_rgb[100 * k + CARRIED] = p.spec.carry_rgb
    albedo[~static] = people_rgb[ids[~static] - 1000]
    shade = np.full(ids.shape, ambient, np.float32)
    T_cw = cam["T_wc"].inverse()
    scene = sim.spec.scene
    if scene.daylight > 0:
        # Outdoors: sunlight and skylight from above (a fixed direction, world z up).
        sun_c = T_cw.R @ np.array([0.35, 0.25, 0.9]) / np.linalg.norm([0.35, 0.25, 0.9])
        cos = np.sum(n * sun_c, axis=-1)
        shade += light_scale * 2.0 * scene.daylight * (0.35 + 0.65 * np.maximum(cos, 0))
    for light in scene.lights:
        lc = T_cw.apply(np.asarray(light))
        v = lc - pts
        d2 = np.sum(v * v, axis=-1)
        cos = np.sum(n * v, axis=-1) / np.sqrt(np.maximum(d2, 1e-9))
        shade += light_scale * 1.6 * np.maximum(cos, 0) / (1 + d2 / 9.0)
    img = albedo * shade[..., None]
    emits = np.zeros(ids.shape, bool)
    emits[static] = tab["emits_light"][ids[static]]
    img[emits] = light_scale * 3.0
    if window > 0:
        img[ids == 1] = window  # the far wall (x-hi face) is a bright window
    weather = scene.weather
    if weather.active:
        # The medium scatters the scene's light back along every ray (airlight): far things
        # fade to a veil at the scene's median brightness (Koschmieder).
        r = np.where(depth > 0, depth * sim._ray_len, np.inf)
        tau = np.exp(-weather.beta_vis * r).astype(np.float32)[..., None]
        img = tau * img + (1 - tau) * np.float32(0.8 * np.median(shade))
    # Auto-exposure: the gain lifts the signal and the read noise alike, so a dark scene turns
    # into noise rather than into a clean but dim image.
    img = img * gain
    img = img + rng.standard_normal(img.shape).astype(np.float32) * noise * gain
    img = np.clip(img, 0, 1) ** (1 / 2.2)
    return np.rint(img * 255).astype(np.uint8)

"""Modality-aware augmentation of training crops.

Each function takes one crop and a seeded ``numpy.random.Generator`` and draws its random numbers
in a fixed order, so a sample is reproduced exactly from its seed. What each modality gets follows
its sensor's failure modes:

- thermal (on the encoded crop, values ~[0, 1]): gain and offset drift, a gamma curve standing in
  for a different AGC setting, sensor noise, defocus blur;
- depth (on metres, before encoding, so values stay metric): whole LiDAR beams lost, range noise,
  isolated missing returns — never a per-frame rescaling;
- RGB (uint8): brightness, per-channel colour gain, occasional grayscale (STARK uses p = 0.05).
"""

from __future__ import annotations

import cv2
import numpy as np

from tirdtrack.config.schema import AugmentConfig

__all__ = ["augment_depth", "augment_rgb", "augment_tir", "flip_box_xywh_norm"]


def augment_tir(x: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    """Encoded thermal crop ``(H, W)`` float32 in [0, 1] → augmented copy, clipped to [0, 1]."""
    u = rng.random(6)
    gamma = float(np.exp((2.0 * u[0] - 1.0) * cfg.tir_gamma))
    gain = 1.0 + (2.0 * u[1] - 1.0) * cfg.tir_gain
    offset = (2.0 * u[2] - 1.0) * cfg.tir_offset
    out = np.power(np.clip(x, 0.0, 1.0), gamma) * gain + offset
    if u[3] < cfg.tir_blur_prob:
        sigma = 0.5 + 0.7 * u[4]
        out = cv2.GaussianBlur(out.astype(np.float32), (0, 0), sigma)
    if cfg.tir_noise_std > 0:
        out = out + rng.standard_normal(out.shape).astype(np.float32) * (u[5] * cfg.tir_noise_std)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def augment_depth(depth_m: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    """Depth crop ``(H, W)`` float32 metres (0 = no return) → augmented copy, still metric.

    Beam dropout zeroes whole crop rows: a VLP-16 beam projects to a near-horizontal curve, and
    across one crop a row is a close, cheap stand-in. Range noise is absolute (LiDAR range error
    does not grow with distance to first order) and is added only where there is a return.
    """
    d = np.array(depth_m, dtype=np.float32, copy=True)
    u = rng.random(3)
    valid = d > 0
    if u[0] < cfg.depth_beam_dropout_prob and cfg.depth_beam_dropout_frac > 0:
        rows = rng.random(d.shape[0]) < cfg.depth_beam_dropout_frac
        d[rows] = 0.0
    if cfg.depth_range_noise_m > 0:
        noise = rng.standard_normal(d.shape).astype(np.float32) * (u[1] * cfg.depth_range_noise_m)
        # a return never becomes "no return" (0) or negative because of noise
        d = np.where(d > 0, np.maximum(d + noise, 1e-3), 0.0).astype(np.float32)
    if cfg.depth_missing_frac > 0:
        drop = rng.random(d.shape) < u[2] * cfg.depth_missing_frac
        d[drop] = 0.0
    d[~valid] = 0.0
    return d


def augment_rgb(rgb: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    """RGB crop ``(H, W, 3)`` uint8 → augmented uint8 copy."""
    u = rng.random(5)
    brightness = 1.0 + (2.0 * u[0] - 1.0) * cfg.rgb_brightness
    colour = 1.0 + (2.0 * u[1:4] - 1.0) * cfg.rgb_color
    out = rgb.astype(np.float32) * (brightness * colour.astype(np.float32))
    if u[4] < cfg.grayscale_prob:
        # ITU-R BT.601 luma, as cv2's RGB2GRAY
        luma = out @ np.array([0.299, 0.587, 0.114], np.float32)
        out = np.repeat(luma[..., None], 3, axis=-1)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def flip_box_xywh_norm(box: np.ndarray) -> np.ndarray:
    """Horizontal flip of a crop-normalised xywh box: ``x → 1 − x − w``."""
    out = np.array(box, dtype=np.float64, copy=True)
    out[..., 0] = 1.0 - out[..., 0] - out[..., 2]
    return out

"""Display images: one thermal window per sequence, fixed metric depth colours."""

from __future__ import annotations

import cv2
import numpy as np

from tirdtrack.annotate.render import DisplayConfig, FrameRenderer
from tirdtrack.core.sequence import Sequence, SequenceMeta


def _seq(tir: list[np.ndarray], depth: list[np.ndarray], kind: str = "dense") -> Sequence:
    h, w = tir[0].shape
    meta = SequenceMeta("s", len(tir), w, h, depth_kind=kind)
    return Sequence(
        meta,
        np.full((len(tir), 4), np.nan),
        {"tir": lambda i: tir[i], "depth": lambda i: depth[i]},
    )


def decode(png: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)


def test_thermal_window_is_the_sequences_percentiles_not_the_frames() -> None:
    bright = np.full((4, 5), 2000, np.uint16)
    ramp = np.arange(20, dtype=np.uint16).reshape(4, 5) * 100
    r = FrameRenderer(_seq([ramp, bright], [np.zeros((4, 5), np.float32)] * 2))
    vals = np.concatenate([ramp.ravel(), bright.ravel()]).astype(float)
    lo, hi = np.percentile(vals, [1, 99.5])
    assert r.tir_window() == (lo, hi)
    img = decode(r.png("tir", 0))
    expected = np.clip((ramp.astype(np.float32) - lo) * (255.0 / (hi - lo)), 0, 255).astype(
        np.uint8
    )
    np.testing.assert_array_equal(img, expected)
    assert r.views == ("tir", "depth")


def test_depth_colours_are_metric_and_no_return_is_black() -> None:
    d = np.zeros((3, 4), np.float32)
    d[0, 0] = 5.0  # half of the 0-10 m range
    d[1, 2] = 12.0  # beyond the range: the last colour
    r = FrameRenderer(_seq([np.zeros((3, 4), np.uint16)], [d]), DisplayConfig(0.0, 10.0))
    img = decode(r.png("depth", 0))
    lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8).reshape(1, -1), cv2.COLORMAP_TURBO)[0]
    np.testing.assert_array_equal(img[0, 0], lut[127])
    np.testing.assert_array_equal(img[1, 2], lut[255])
    assert (img[2] == 0).all()


def test_sparse_depth_spreads_to_the_nearest_return() -> None:
    d = np.zeros((5, 5), np.float32)
    d[2, 2] = 4.0
    d[2, 3] = 2.0
    r = FrameRenderer(_seq([np.zeros((5, 5), np.uint16)], [d], kind="sparse"))
    img = decode(r.png("depth", 0))
    valid = img.any(axis=2)
    assert valid[1:4, 1:5].all() and not valid[0].any() and not valid[:, 0].any()
    # where both returns are in reach the nearer one (2 m) is shown
    lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8).reshape(1, -1), cv2.COLORMAP_TURBO)[0]
    np.testing.assert_array_equal(img[2, 2], lut[51])
    np.testing.assert_array_equal(img[2, 1], lut[102])

"""Crop geometry: hand-computed STARK parameters, exact round trips, modality alignment."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.boxes import xywh_to_cxcywh
from tirdtrack.core.crop import (
    box_from_crop,
    box_to_crop,
    clip_box_margin,
    crop_image,
    crop_mask,
    crop_modalities,
    crop_params,
    jitter_box,
)


def test_params_hand_computed_and_stark_edge_case() -> None:
    # stark.md §2.1: box [105,85,10,10] in a 120x100 image, factor 2 -> side 20, x1=100, y1=80;
    # the crop reaches the right/bottom edge, so STARK's off-by-one pads one column and one row.
    p = crop_params([105, 85, 10, 10], 2.0, 40)
    assert (p.x1, p.y1, p.crop_size, p.output_size) == (100, 80, 20, 40)
    assert p.resize_factor == 2.0
    assert p.padding(120, 100) == (0, 0, 1, 1)
    img = np.arange(100 * 120, dtype=np.float32).reshape(100, 120) + 1.0
    win = crop_image(img, crop_params([105, 85, 10, 10], 2.0, 20), interpolation="nearest")
    assert np.array_equal(win[:19, :19], img[80:99, 100:119])
    assert np.all(win[:, 19] == 0) and np.all(win[19, :] == 0)
    # side = ceil(sqrt(w h) * factor): sqrt(12*3)=6, *2.5 = 15
    assert crop_params([0, 0, 12, 3], 2.5, 16).crop_size == 15
    assert crop_params([0, 0, 12.1, 3], 2.5, 16).crop_size == 16


def test_bankers_rounding_of_corner() -> None:
    # cx = 3.5, side 6 -> x1 = round(0.5) = 0 in Python (not 1)
    assert crop_params([2, 2, 3, 3], 2.0, 6).x1 == 0
    assert crop_params([3, 3, 3, 3], 2.0, 6).x1 == 2  # round(1.5) = 2


def test_invalid_boxes_raise() -> None:
    with pytest.raises(ValueError, match="finite"):
        crop_params([np.nan, 0, 1, 1], 2.0, 16)
    with pytest.raises(ValueError, match="w, h > 0"):
        crop_params([0, 0, 0, 5], 2.0, 16)


def test_mask_marks_padding() -> None:
    p = crop_params([0, 0, 10, 10], 2.0, 20)  # side 20 around centre (5, 5): x1 = y1 = -5
    mask = crop_mask(p, 50, 50)
    assert mask.shape == (20, 20)
    assert mask[:5].all() and mask[:, :5].all()
    assert not mask[5:, 5:].any()
    # a crop fully inside the image has no padding at all
    assert not crop_mask(crop_params([20, 20, 5, 5], 2.0, 32), 50, 50).any()


def test_box_round_trip_is_exact() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        box = np.array([*rng.uniform(-20, 200, 2), *rng.uniform(2, 80, 2)])
        ref = jitter_box(box, 4.5, 0.5, rng)
        p = crop_params(ref, 5.0, 128)
        in_crop = box_to_crop(box, p)
        norm = xywh_to_cxcywh(in_crop) / p.output_size
        np.testing.assert_allclose(box_from_crop(norm, p), box, atol=1e-9)


def test_box_to_crop_matches_pixels() -> None:
    # a filled rectangle at integer pixels; the crop is scaled by an integer factor, so the
    # rectangle's extent in the crop is exactly box_to_crop of the box
    img = np.zeros((120, 160), np.uint8)
    box = np.array([40.0, 30.0, 16.0, 25.0])
    img[30:55, 40:56] = 255
    p = crop_params([44, 38, 20, 20], 2.0, 120)  # side 40, scale 3
    assert p.resize_factor == 3.0
    crop = crop_image(img, p, interpolation="nearest")
    ys, xs = np.nonzero(crop)
    measured = [xs.min(), ys.min(), xs.max() + 1 - xs.min(), ys.max() + 1 - ys.min()]
    np.testing.assert_allclose(box_to_crop(box, p), measured)


@pytest.mark.parametrize(
    ("box", "factor", "out"),
    [([50.3, 41.7, 17.0, 23.0], 3.3, 80), ([50.0, 40.0, 20.0, 20.0], 3.3, 22)],
)
def test_tir_and_depth_crops_stay_aligned(box: list[float], factor: float, out: int) -> None:
    # 8x8 blocks with distinct values in both modalities (depth = tir / 1000 m), cropped jointly
    # at a non-integer scale. Depth (nearest) must hold only real block depths, never blends; and
    # every output pixel whose bilinear footprint lies inside one block must read that block in
    # both TIR and depth — a half-pixel shift between the two resamplers would break this.
    h, w = 96, 128
    blocks = np.arange((h // 8) * (w // 8), dtype=np.uint16).reshape(h // 8, w // 8) * 100 + 1000
    tir = np.kron(blocks, np.ones((8, 8), np.uint16))
    depth = tir.astype(np.float32) / 1000.0
    p = crop_params(box, factor, out)
    assert p.x1 >= 0 and p.y1 >= 0 and p.x1 + p.crop_size < w and p.y1 + p.crop_size < h
    crops = crop_modalities({"tir": tir, "depth": depth, "rgb": None}, p)
    assert set(crops) == {"tir", "depth"}
    d, t = crops["depth"], crops["tir"]
    assert d.dtype == np.float32 and t.dtype == np.uint16 and d.shape == t.shape == (out, out)
    assert set(np.unique(d)) <= set(np.unique(depth))
    # source coordinate of each output pixel centre (continuous; pixel i covers [i, i+1))
    src = (np.arange(out) + 0.5) / p.resize_factor
    lo = np.floor(src - 0.5).astype(int)
    same_x = (p.x1 + lo) // 8 == (p.x1 + lo + 1) // 8
    same_y = (p.y1 + lo) // 8 == (p.y1 + lo + 1) // 8
    inside = same_y[:, None] & same_x[None, :]
    assert inside.mean() > 0.5
    block = blocks[((p.y1 + lo) // 8)[:, None], ((p.x1 + lo) // 8)[None, :]]
    assert np.array_equal(t[inside], block[inside])
    np.testing.assert_allclose(d[inside], block[inside].astype(np.float32) / 1000.0, rtol=1e-6)


def test_multichannel_and_padding_value() -> None:
    rgb = np.full((30, 40, 3), 200, np.uint8)
    p = crop_params([0, 0, 8, 8], 2.0, 32)
    out = crop_image(rgb, p, pad_value=0)
    assert out.shape == (32, 32, 3) and out.dtype == np.uint8
    assert out[0, 0].tolist() == [0, 0, 0] and out[-1, -1].tolist() == [200, 200, 200]
    one = crop_image(rgb[..., :1], p)
    assert one.shape == (32, 32, 1)


def test_clip_box_margin_hand_values() -> None:
    np.testing.assert_allclose(clip_box_margin([-5, 3, 20, 10], 100, 80), [0, 3, 15, 10])
    np.testing.assert_allclose(clip_box_margin([95, 75, 20, 20], 100, 80), [90, 70, 10, 10])


def test_jitter_zero_is_identity_and_statistics() -> None:
    rng = np.random.default_rng(1)
    box = np.array([10.0, 20.0, 30.0, 40.0])
    np.testing.assert_allclose(jitter_box(box, 0.0, 0.0, rng), box)
    j = np.stack([jitter_box(box, 4.5, 0.5, rng) for _ in range(4000)])
    # log-scale changes are N(0, 0.5^2); centre shift is bounded by sqrt(w'h')*4.5/2
    assert np.std(np.log(j[:, 2] / 30.0)) == pytest.approx(0.5, rel=0.05)
    cx = j[:, 0] + 0.5 * j[:, 2] - 25.0
    bound = np.sqrt(j[:, 2] * j[:, 3]) * 2.25
    assert np.all(np.abs(cx) <= bound + 1e-9)
    a = jitter_box(box, 4.5, 0.5, np.random.default_rng(7))
    b = jitter_box(box, 4.5, 0.5, np.random.default_rng(7))
    assert np.array_equal(a, b)

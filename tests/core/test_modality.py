"""Fixed modality encodings: hand-computed values, shapes, and no per-frame rescaling."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from tirdtrack.core.modality import (
    InputEncoding,
    encode,
    encode_depth,
    encode_rgb,
    encode_tir,
    input_channels,
)
from tirdtrack.core.sequence import TirEncoding

RAW = TirEncoding(16, "raw", 0.01, -273.15)  # TLinear centikelvin, as the simulator declares


def test_tir_range_hand_values_and_shapes() -> None:
    crop = np.array([[500, 1000], [1500, 2500]], dtype=np.uint16)
    out = encode_tir(crop, RAW, "range", 1000.0, 2000.0)
    assert out.shape == (1, 1, 2, 2) and out.dtype == torch.float32
    np.testing.assert_allclose(out[0, 0].numpy(), [[0.0, 0.0], [0.5, 1.0]])
    batched = encode_tir(np.stack([crop, crop]), RAW, "range", 1000.0, 2000.0)
    assert batched.shape == (2, 1, 2, 2)


def test_tir_celsius_window() -> None:
    crop = np.array([[30315, 27315]], dtype=np.uint16)  # 30 °C, 0 °C
    out = encode_tir(crop, RAW, "celsius", 0.0, 50.0)
    np.testing.assert_allclose(out[0, 0].numpy(), [[0.6, 0.0]], atol=1e-6)


def test_tir_agc_and_refusals() -> None:
    agc = TirEncoding(8, "agc")
    crop = np.array([[255, 51]], dtype=np.uint8)
    np.testing.assert_allclose(encode_tir(crop, agc, "agc")[0, 0].numpy(), [[1.0, 0.2]])
    with pytest.raises(ValueError, match="AGC"):
        encode_tir(crop, agc, "range")
    with pytest.raises(ValueError, match="calibration"):
        encode_tir(np.zeros((2, 2), np.uint16), TirEncoding(), "celsius")


def test_tir_per_crop_only_when_asked() -> None:
    a = np.array([[10, 20], [30, 30]], dtype=np.uint16)
    out = encode_tir(np.stack([a, np.full((2, 2), 7, np.uint16)]), RAW, "per_crop")
    np.testing.assert_allclose(out[0, 0].numpy(), [[0.0, 0.5], [1.0, 1.0]])
    np.testing.assert_array_equal(out[1, 0].numpy(), 0.0)  # flat crop → 0, not NaN


def test_tir_per_crop_ignores_zero_padding() -> None:
    # a crop that left the image: zero padding beside room-temperature counts must not set the
    # minimum (else the image would land in [0.999, 1])
    a = np.array([[0, 0, 29000], [0, 29500, 30000]], dtype=np.uint16)
    out = encode_tir(a, RAW, "per_crop")[0, 0].numpy()
    np.testing.assert_allclose(out, [[0.0, 0.0, 0.0], [0.0, 0.5, 1.0]])


def test_depth_fixed_metric_encoding() -> None:
    d = np.array([[0.0, 0.5, 10.0, 5.25, 20.0, np.nan]], dtype=np.float32)
    out = encode_depth(d, 0.5, 10.0)
    # no return 0; near 1.0; far 0.1; 5.25 m is half-way → 1 − 0.45; beyond range saturates.
    np.testing.assert_allclose(out[0, 0].numpy(), [[0.0, 1.0, 0.1, 0.55, 0.1, 0.0]], atol=1e-6)
    with_mask = encode_depth(d, 0.5, 10.0, valid_channel=True)
    assert with_mask.shape == (1, 2, 1, 6)
    np.testing.assert_array_equal(with_mask[0, 1].numpy(), [[0, 1, 1, 1, 1, 0]])


def test_depth_same_distance_same_value_in_any_frame() -> None:
    # Per-frame min–max scaling would give 3 m different values in these two crops.
    near = np.array([[1.0, 3.0]], np.float32)
    far = np.array([[3.0, 9.0]], np.float32)
    a = encode_depth(near, 0.5, 10.0)[0, 0, 0, 1]
    b = encode_depth(far, 0.5, 10.0)[0, 0, 0, 0]
    assert a == b


def test_rgb_imagenet_normalisation() -> None:
    px = np.array([[[255, 0, 128]]], dtype=np.uint8)
    out = encode_rgb(px)
    assert out.shape == (1, 3, 1, 1)
    expect = [(1.0 - 0.485) / 0.229, (0.0 - 0.456) / 0.224, (128 / 255 - 0.406) / 0.225]
    np.testing.assert_allclose(out[0, :, 0, 0].numpy(), expect, rtol=1e-6)
    with pytest.raises(ValueError, match="H, W, 3"):
        encode_rgb(np.zeros((4, 4), np.uint8))


def test_dispatch_channels_and_validation() -> None:
    enc = InputEncoding(tir_mode="celsius", tir_min=0.0, tir_max=50.0, depth_valid_channel=True)
    assert [input_channels(m, enc) for m in ("tir", "depth", "rgb")] == [1, 2, 3]
    tir = encode("tir", np.full((3, 4), 30315, np.uint16), enc, RAW)
    np.testing.assert_allclose(tir.numpy(), 0.6, atol=1e-6)
    assert encode("depth", np.ones((3, 4), np.float32), enc).shape == (1, 2, 3, 4)
    with pytest.raises(ValueError, match="modality"):
        encode("lidar", np.zeros((2, 2)), enc)
    with pytest.raises(ValueError, match="tir_mode"):
        InputEncoding(tir_mode="minmax")
    with pytest.raises(ValueError, match="depth_min_m"):
        InputEncoding(depth_min_m=5.0, depth_max_m=1.0)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.01, 200.0), min_size=2, max_size=16))
def test_depth_nearer_is_never_smaller_and_returns_stay_above_zero(values: list[float]) -> None:
    d = np.sort(np.asarray(values, np.float32))[None]
    out = encode_depth(d, 0.5, 10.0)[0, 0, 0].numpy()
    assert np.all(np.diff(out) <= 0)  # sorted near → far: encoded values never increase
    assert np.all(out >= 0.1 - 1e-7)  # a real return is always distinguishable from "none" (0)


def test_tir_as_rgb8_hand_values() -> None:
    from tirdtrack.core.modality import tir_as_rgb8

    agc = np.array([[0, 128], [255, 7]], dtype=np.uint8)
    out = tir_as_rgb8(agc)
    assert out.shape == (2, 2, 3) and out.dtype == np.uint8
    assert (out == agc[:, :, None]).all()  # 8-bit frames are only replicated
    # 16-bit counts 0..100 in a ramp: the 0th..100th percentile window maps 40 → 102
    ramp = np.arange(101, dtype=np.uint16).reshape(1, 101)
    out = tir_as_rgb8(ramp, 0.0, 100.0)
    assert out[0, 0, 0] == 0 and out[0, 100, 2] == 255 and out[0, 40, 1] == 102
    # the default 1st..99th window saturates the tails
    out = tir_as_rgb8(ramp)
    assert out[0, 1, 0] == 0 and out[0, 99, 0] == 255
    with pytest.raises(ValueError, match="thermal frame"):
        tir_as_rgb8(np.zeros((2, 2, 3), dtype=np.uint16))


def test_agc_frames_fall_back_to_the_configured_mode() -> None:
    from tirdtrack.core.modality import InputEncoding, encode

    agc = np.array([[10, 20], [30, 30]], dtype=np.uint8)
    radiometric = InputEncoding(tir_mode="celsius", tir_min=0.0, tir_max=50.0)
    with pytest.raises(ValueError, match="AGC"):
        encode("tir", agc, radiometric, TirEncoding(8, "agc"))
    both = InputEncoding(tir_mode="celsius", tir_min=0.0, tir_max=50.0, tir_agc_mode="per_crop")
    out = encode("tir", agc, both, TirEncoding(8, "agc"))[0, 0].numpy()
    np.testing.assert_allclose(out, [[0.0, 0.5], [1.0, 1.0]])
    with pytest.raises(ValueError, match="tir_agc_mode"):
        InputEncoding(tir_agc_mode="celsius")

"""Sine positional encoding against stark.md §1.2 (hand values and the formula)."""

from __future__ import annotations

import math

import numpy as np
import torch

from tirdtrack.models.position import sine_position_encoding


def test_stark_values_at_first_search_token() -> None:
    pos = sine_position_encoding(None, 20, 20)
    assert pos.shape == (1, 256, 20, 20)
    # stark.md §1.2 [run]: ch0 = sin(2π·1/20) = 0.3090, ch1 = cos(2π/20) = 0.9511; ch128.. same (x).
    assert abs(pos[0, 0, 0, 0].item() - 0.3090) < 1e-4
    assert abs(pos[0, 1, 0, 0].item() - 0.9511) < 1e-4
    assert abs(pos[0, 128, 0, 0].item() - 0.3090) < 1e-4
    assert abs(pos[0, 129, 0, 0].item() - 0.9511) < 1e-4


def test_formula_interleaving_and_halves() -> None:
    h, w = 8, 5
    pos = sine_position_encoding(None, h, w).numpy()[0]
    r, c = 3, 4
    y = (r + 1) / (h + 1e-6) * 2 * math.pi
    x = (c + 1) / (w + 1e-6) * 2 * math.pi
    for i in (0, 1, 6, 7, 127):
        dim_t = 10000 ** (2 * (i // 2) / 128)
        f = math.sin if i % 2 == 0 else math.cos
        np.testing.assert_allclose(pos[i, r, c], f(y / dim_t), atol=1e-5)
        np.testing.assert_allclose(pos[128 + i, r, c], f(x / dim_t), atol=1e-5)


def test_mask_all_false_equals_no_mask_and_padding_renormalises() -> None:
    free = sine_position_encoding(None, 6, 6)
    mask = torch.zeros(2, 6, 6, dtype=torch.bool)
    torch.testing.assert_close(sine_position_encoding(mask, 6, 6), free.expand(2, -1, -1, -1))
    mask[1, :, 3:] = True  # right half padded: x counts stop at 3, normalised by the last column
    padded = sine_position_encoding(mask, 6, 6)
    expect_x = 3 / (3 + 1e-6) * 2 * math.pi  # last real column reaches 2π
    np.testing.assert_allclose(padded[1, 128, 0, 2].item(), math.sin(expect_x), atol=1e-5)
    torch.testing.assert_close(padded[0], free[0])

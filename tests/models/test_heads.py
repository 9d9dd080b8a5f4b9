"""Corner head soft-argmax convention, score head and the multi-modality merge."""

from __future__ import annotations

import pytest
import torch

from tirdtrack.models.heads import CornerHead, ScoreHead, SearchMerge


def _peak(h: int, w: int, r: int, c: int) -> torch.Tensor:
    score = torch.full((1, 1, h, w), -1e4)
    score[0, 0, r, c] = 0.0
    return score


def test_soft_argmax_is_index_times_stride_over_size() -> None:
    head = CornerHead(8, 8)
    x, y = head._soft_argmax(_peak(20, 20, 3, 7))
    # STARK: coord = index · 16 / 320 with no half-cell offset (stark.md §1.6, §8.1).
    assert abs(x.item() - 7 * 16 / 320) < 1e-6 and abs(y.item() - 3 * 16 / 320) < 1e-6
    lite = CornerHead(8, 8, offset=0.5)
    x, y = lite._soft_argmax(_peak(20, 20, 3, 7))
    assert abs(x.item() - 7.5 / 20) < 1e-6 and abs(y.item() - 3.5 / 20) < 1e-6
    # Uniform map: mean of 0..19 / 20 = 0.475.
    x, _ = head._soft_argmax(torch.zeros(1, 1, 20, 20))
    assert abs(x.item() - 0.475) < 1e-6


def test_corner_head_layout_matches_official_names() -> None:
    head = CornerHead(256, 256)
    shapes = {k: tuple(v.shape) for k, v in head.state_dict().items()}
    assert shapes["conv1_tl.0.weight"] == (256, 256, 3, 3)
    assert shapes["conv4_br.0.weight"] == (32, 64, 3, 3)
    assert shapes["conv5_tl.weight"] == (1, 32, 1, 1)
    assert shapes["conv2_tl.1.num_batches_tracked"] == ()
    assert sum(p.numel() for p in head.parameters()) == 1_956_738  # stark.md §4.2
    out = CornerHead(16, 16)(torch.randn(2, 16, 5, 5))
    assert out.shape == (2, 4) and bool(((out >= 0) & (out <= 1)).all())


def test_score_head() -> None:
    head = ScoreHead(256)
    assert sum(p.numel() for p in head.parameters()) == 131_841
    assert head(torch.randn(3, 256)).shape == (3,)


def test_merge_modes() -> None:
    a, b = torch.randn(2, 8, 4, 4), torch.randn(2, 8, 4, 4)
    torch.testing.assert_close(SearchMerge("sum", 8, 2)([a, b]), a + b)
    assert SearchMerge("concat", 8, 2)([a, b]).shape == (2, 8, 4, 4)
    gate = SearchMerge("gate", 8, 2)
    # Softmax weights sum to one: identical maps come back unchanged.
    torch.testing.assert_close(gate([a, a]), a)
    assert not list(SearchMerge("gate", 8, 1).parameters())
    with pytest.raises(ValueError, match="merge"):
        SearchMerge("max", 8, 2)

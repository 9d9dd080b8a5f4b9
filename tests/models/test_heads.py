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
    head = CornerHead(8, 8, stride=16)
    x, y = head._soft_argmax(_peak(20, 20, 3, 7))
    # STARK: coord = index · 16 px with no half-cell offset (stark.md §1.6, §8.1), then / 320.
    assert abs(x.item() - 7 * 16) < 1e-4 and abs(y.item() - 3 * 16) < 1e-4
    lite = CornerHead(8, 8, offset=0.5, stride=16)
    x, y = lite._soft_argmax(_peak(20, 20, 3, 7))
    assert abs(x.item() - 7.5 * 16) < 1e-4 and abs(y.item() - 3.5 * 16) < 1e-4
    # Uniform map: mean of 0..19 × 16 = 152 px = 0.475 of the 320 px crop.
    x, _ = head._soft_argmax(torch.zeros(1, 1, 20, 20))
    assert abs(x.item() - 152.0) < 1e-4
    # the normalised corners do not depend on the stride, to the last bit
    torch.manual_seed(0)
    feats = torch.randn(2, 8, 5, 7)
    a, b = CornerHead(8, 8).eval(), CornerHead(8, 8, stride=16).eval()
    b.load_state_dict(a.state_dict())
    assert torch.equal(a(feats), b(feats))


def test_corner_head_layout_matches_official_names() -> None:
    head = CornerHead(256, 256)
    shapes = {k: tuple(v.shape) for k, v in head.state_dict().items()}
    assert shapes["conv1_tl.0.weight"] == (256, 256, 3, 3)
    assert shapes["conv4_br.0.weight"] == (32, 64, 3, 3)
    assert shapes["conv5_tl.weight"] == (1, 32, 1, 1)
    assert shapes["conv2_tl.1.num_batches_tracked"] == ()
    assert sum(p.numel() for p in head.parameters()) == 1_956_738  # stark.md §4.2
    out = CornerHead(16, 16)(torch.randn(2, 16, 5, 5))
    assert out.shape == (2, 4) and bool(((out >= 0) & (out <= 0.8 + 1e-6)).all())  # max 4/5
    # Non-square maps normalise x by the width and y by the height.
    flat = CornerHead(16, 16).eval()
    for conv in flat.modules():
        if isinstance(conv, torch.nn.Conv2d):
            torch.nn.init.zeros_(conv.weight)
            torch.nn.init.zeros_(conv.bias)
    wide = flat(torch.randn(1, 16, 4, 8))  # all-zero score maps → uniform → mean cell
    torch.testing.assert_close(wide, torch.tensor([[3.5 / 8, 1.5 / 4, 3.5 / 8, 1.5 / 4]]))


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


def test_soft_argmax_bitwise_equals_the_stark_formulation() -> None:
    # stark.md §1.6 written out: coord_x[k] = (k mod 20)·16, coord_y[k] = floor(k/20)·16,
    # E = Σ p·coord over the flattened softmax, stacked corners divided by img_sz = 320.
    score = torch.randn(3, 1, 20, 20, generator=torch.Generator().manual_seed(0))
    k = torch.arange(400)
    coord_x, coord_y = (
        ((k % 20) * 16).float(),
        (torch.div(k, 20, rounding_mode="floor") * 16).float(),
    )
    prob = score.view(3, 400).softmax(dim=1)
    ref = torch.stack(((coord_x * prob).sum(1), (coord_y * prob).sum(1)), dim=1) / 320
    head = CornerHead(8, 8, stride=16)
    x, y = head._soft_argmax(score)
    ours = torch.stack((x, y), dim=1) / torch.tensor([320.0, 320.0])
    assert torch.equal(ours, ref)

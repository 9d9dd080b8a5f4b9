"""``SearchOutput``: the typed search result and the one decode both backends share."""

from __future__ import annotations

import pytest
import torch

from tirdtrack.models.output import SearchOutput


def _maps() -> SearchOutput:
    # two peaks: cell (0, 0) at p = 0.9, cell (3, 3) at p = 0.8; size 0.25, offset 0.5
    heat = torch.full((1, 4, 4), 0.01)
    heat[0, 0, 0], heat[0, 3, 3] = 0.9, 0.8
    return SearchOutput(
        center_logits=torch.logit(heat),
        size_map=torch.full((1, 2, 4, 4), 0.25),
        offset_map=torch.full((1, 2, 4, 4), 0.5),
    )


def test_centre_maps_decode_at_the_weighted_maximum() -> None:
    out = _maps()
    assert out.has_score_map
    plain = out.decode()
    # cell (0, 0) centre = (0 + 0.5) / 4 = 0.125
    torch.testing.assert_close(plain.boxes_cxcywh_norm, torch.tensor([[0.125, 0.125, 0.25, 0.25]]))
    torch.testing.assert_close(plain.scores, torch.tensor([0.9]))
    # a prior favouring the far corner moves the box there; the score stays that cell's own
    window = torch.ones(4, 4)
    window[0, 0] = 0.5
    moved = out.decode(window)
    torch.testing.assert_close(moved.boxes_cxcywh_norm, torch.tensor([[0.875, 0.875, 0.25, 0.25]]))
    torch.testing.assert_close(moved.scores, torch.tensor([0.8]))
    # a score head, when there is one, is the presence score
    with_head = SearchOutput(**{**out.__dict__, "score_logits": torch.tensor([0.0])})
    torch.testing.assert_close(with_head.decode(window).scores, torch.tensor([0.5]))
    assert set(out.as_dict()) == {
        "boxes",
        "boxes_xyxy",
        "center_logits",
        "size_map",
        "offset_map",
        "score_logits",
    }


def test_box_output_ignores_the_window_and_scores_one_without_a_head() -> None:
    out = SearchOutput(boxes_xyxy=torch.tensor([[0.25, 0.5, 0.75, 1.0]]))
    assert not out.has_score_map
    found = out.decode(torch.zeros(4, 4))
    torch.testing.assert_close(found.boxes_cxcywh_norm, torch.tensor([[0.5, 0.75, 0.5, 0.5]]))
    torch.testing.assert_close(found.scores, torch.tensor([1.0]))
    assert "score_logits" not in out.as_dict()
    with pytest.raises(ValueError, match="either boxes_xyxy or the centre-head maps"):
        SearchOutput()
    with pytest.raises(ValueError, match="come together"):
        SearchOutput(boxes_xyxy=torch.zeros(1, 4), center_logits=torch.zeros(1, 4, 4))

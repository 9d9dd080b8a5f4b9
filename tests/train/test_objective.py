"""Objective: the stage picks the head whose loss trains; parts are detached and carry the total.

(The losses themselves are the heads': ``tests/models/test_losses.py``.)
"""

from __future__ import annotations

import pytest
import torch

from tirdtrack.models import build_model
from tirdtrack.models.losses import LossTargets, LossWeights
from tirdtrack.train import Objective
from tirdtrack.train.objective import stage_head

from ..models.models_tiny import inputs, tiny_config


def _batch(b: int = 2) -> dict[str, torch.Tensor]:
    return {
        "search_box": torch.tensor([[0.3, 0.2, 0.2, 0.4], [0.5, 0.5, 0.3, 0.3]])[:b],
        "label": torch.tensor([1.0, 0.0])[:b],
    }


@pytest.mark.parametrize(
    ("head_type", "score_head"), [("corner", True), ("center", False), ("center", True)]
)
def test_the_stage_asks_its_head(head_type: str, score_head: bool) -> None:
    cfg = tiny_config(
        "stark_t_fast", f"model.head.type={head_type}", f"model.head.score_head={score_head}"
    )
    torch.manual_seed(0)
    net = build_model(cfg)
    net.eval()
    with torch.no_grad():
        out = net(inputs(net, cfg.template_size), inputs(net, cfg.search_size, seed=1))
    batch = _batch()
    assert stage_head(net, "box") is net.box_head
    weights = LossWeights(l1=3.0, giou=1.5, score=0.5)
    total, parts = Objective.for_stage(net, "box", 3.0, 1.5, 0.5)(out, batch)
    want, want_parts = net.box_head.loss(out, LossTargets.from_batch(batch), weights)
    assert torch.equal(total, want) and torch.equal(parts["total"], want)
    assert set(parts) == {*want_parts, "total"}
    assert ("focal" in parts) == (head_type == "center")
    assert all(not v.requires_grad for v in parts.values())
    if score_head:
        assert stage_head(net, "score") is net.score_head
        total, parts = Objective.for_stage(net, "score", score_weight=0.5)(out, batch)
        assert set(parts) == {"score", "total"}
        torch.testing.assert_close(total, 0.5 * parts["score"])
    else:
        with pytest.raises(ValueError, match="score head"):
            Objective.for_stage(net, "score")


def test_unknown_stage_is_refused() -> None:
    net = build_model(tiny_config("stark_t_fast"))
    with pytest.raises(ValueError, match="unknown stage 'boxes'"):
        stage_head(net, "boxes")


def test_the_gradient_reaches_the_outputs() -> None:
    from tirdtrack.models.heads import CornerHead

    pred = torch.tensor([[0.0, 0.0, 0.5, 0.5], [0.1, 0.1, 0.2, 0.2]], requires_grad=True)
    total, _ = Objective(CornerHead(8, 8))({"boxes_xyxy": pred}, _batch())
    total.backward()
    assert pred.grad is not None
    assert float(pred.grad[0].abs().sum()) > 0 and float(pred.grad[1].abs().sum()) == 0.0

"""Objective: hand-computed L1 / GIoU, ground-truth clamping, BCE, named parts."""

from __future__ import annotations

import math

import pytest
import torch

from tirdtrack.train import Objective, gt_xyxy_clamped


def test_gt_clamped_to_crop() -> None:
    gt = gt_xyxy_clamped(torch.tensor([[-0.1, 0.2, 0.5, 1.0]]))
    torch.testing.assert_close(gt, torch.tensor([[0.0, 0.2, 0.4, 1.0]]))


def test_box_loss_hand_values() -> None:
    # pred [0,0,0.5,0.5] vs gt [0.25,0.25,0.5,0.5] (xywh) = [0.25,0.25,0.75,0.75] (xyxy)
    # L1 = mean(|0-.25|,|0-.25|,|.5-.75|,|.5-.75|) = 0.25
    # IoU = 0.0625 / (0.25+0.25-0.0625) = 1/7; hull = 0.75^2 = 0.5625; union = 0.4375
    # GIoU = 1/7 - (0.5625-0.4375)/0.5625 = 1/7 - 2/9
    out = {"boxes_xyxy": torch.tensor([[0.0, 0.0, 0.5, 0.5]])}
    batch = {"search_box": torch.tensor([[0.25, 0.25, 0.5, 0.5]]), "label": torch.ones(1)}
    total, parts = Objective("box", 5.0, 2.0)(out, batch)
    giou = 1 / 7 - 2 / 9
    assert parts["l1"].item() == pytest.approx(0.25, abs=1e-6)
    assert parts["giou"].item() == pytest.approx(1 - giou, abs=1e-6)
    assert total.item() == pytest.approx(5 * 0.25 + 2 * (1 - giou), abs=1e-5)
    assert parts["iou"].item() == pytest.approx(1 / 7, abs=1e-6)


def test_box_loss_ignores_negatives_and_score_stage_bce() -> None:
    out = {
        "boxes_xyxy": torch.tensor([[0.1, 0.1, 0.4, 0.4], [0.0, 0.0, 1.0, 1.0]]),
        "score_logits": torch.tensor([2.0, -1.0]),
    }
    batch = {
        "search_box": torch.tensor([[0.1, 0.1, 0.3, 0.3], [0, 0, 0, 0]]),
        "label": torch.tensor([1.0, 0.0]),
    }
    _, parts = Objective("box")(out, batch)
    assert parts["l1"].item() == pytest.approx(0.0, abs=1e-7)
    total, parts = Objective("score", score_weight=1.0)(out, batch)
    expect = (math.log1p(math.exp(-2.0)) + math.log1p(math.exp(-1.0))) / 2
    assert total.item() == pytest.approx(expect, abs=1e-6)
    assert set(parts) == {"score", "total"}
    with pytest.raises(ValueError, match="score head"):
        Objective("score")({"boxes_xyxy": out["boxes_xyxy"]}, batch)

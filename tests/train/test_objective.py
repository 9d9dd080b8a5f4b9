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


# -- centre head -----------------------------------------------------------------------------------


def test_gaussian_radius_meets_the_overlap_in_its_worst_case() -> None:
    from tirdtrack.train.objective import gaussian_radius

    h, w = torch.tensor([10.0, 4.0]), torch.tensor([10.0, 12.0])
    r = gaussian_radius(h, w, 0.7)
    shifted = (h - r) * (w - r) / (2 * h * w - (h - r) * (w - r))  # both corners moved by r
    shrunk = (h - 2 * r) * (w - 2 * r) / (h * w)
    grown = h * w / ((h + 2 * r) * (w + 2 * r))
    worst = torch.minimum(torch.minimum(shifted, shrunk), grown)
    assert bool((worst >= 0.7 - 1e-5).all())
    assert bool((torch.stack([shifted, shrunk, grown]).sub(0.7).abs().min(0).values < 1e-4).all())


def test_center_targets_hand_values() -> None:
    from tirdtrack.train.objective import center_targets

    # box centre (0.45, 0.65) on a 10 × 10 grid: cell (row 6, col 4), offset (0.5, 0.5)
    gt = torch.tensor([[0.35, 0.45, 0.55, 0.85]])
    heat, row, col, offset = center_targets(gt, 10, 10)
    assert (int(row), int(col)) == (6, 4)
    torch.testing.assert_close(offset, torch.tensor([[0.5, 0.5]]))
    assert float(heat[0, 6, 4]) == 1.0 and float(heat.max()) == 1.0
    assert float(heat[0, 6, 5]) < 1.0 and float(heat[0, 0, 0]) < 1e-3


def test_focal_loss_hand_values() -> None:
    from tirdtrack.train.objective import focal_loss

    zero = torch.zeros(1, 1, 2)
    target = torch.tensor([[[1.0, 0.0]]])
    # logit 0: p = 0.5; positive -(0.5)² ln 0.5, negative -(1)⁴ (0.5)² ln 0.5
    expected = 2 * 0.25 * math.log(2)
    assert abs(float(focal_loss(zero, target, 1.0)) - expected) < 1e-6
    # a half-target neighbour is down-weighted by (1 - 0.5)^4
    half = torch.tensor([[[1.0, 0.5]]])
    assert abs(float(focal_loss(zero, half, 1.0)) - 0.25 * math.log(2) * (1 + 0.0625)) < 1e-6
    assert math.isfinite(float(focal_loss(torch.full((1, 1, 2), 80.0), target, 1.0)))


def _center_outputs(gt_xyxy: torch.Tensor, side: int = 10) -> dict[str, torch.Tensor]:
    from tirdtrack.train.objective import center_targets

    heat, row, col, offset = center_targets(gt_xyxy, side, side)
    b = gt_xyxy.shape[0]
    logits = torch.where(heat >= 1.0, torch.tensor(20.0), torch.tensor(-20.0))
    size = torch.zeros(b, 2, side, side)
    off = torch.zeros(b, 2, side, side)
    ar = torch.arange(b)
    size[ar, :, row, col] = torch.stack(
        (gt_xyxy[:, 2] - gt_xyxy[:, 0], gt_xyxy[:, 3] - gt_xyxy[:, 1]), 1
    )
    off[ar, :, row, col] = offset
    from tirdtrack.models.heads import decode_center

    xyxy, _ = decode_center(logits, size, off)
    return {"center_logits": logits, "size_map": size, "offset_map": off, "boxes_xyxy": xyxy}


def test_center_objective_is_zero_for_a_perfect_prediction_and_counts_negatives() -> None:
    gt_xywh = torch.tensor([[0.3, 0.2, 0.2, 0.4], [0.5, 0.5, 0.3, 0.3]])
    gt_xyxy = torch.cat([gt_xywh[:, :2], gt_xywh[:, :2] + gt_xywh[:, 2:]], 1)
    out = _center_outputs(gt_xyxy)
    batch = {"search_box": gt_xywh, "label": torch.tensor([1.0, 1.0])}
    total, parts = Objective("box")(out, batch)
    assert float(parts["l1"]) < 1e-6 and float(parts["giou"]) < 1e-5
    assert float(parts["iou"]) > 1 - 1e-5 and float(total) < 1e-3
    # the second sample as a negative: its confident peak is now a false positive
    batch = {"search_box": gt_xywh, "label": torch.tensor([1.0, 0.0])}
    _, parts = Objective("box")(out, batch)
    assert float(parts["focal"]) > 10.0

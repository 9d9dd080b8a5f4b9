"""Heads' losses: hand-computed values, the clamped ground truth, the centre head's targets and
focal loss, and bit-parity of every head's loss with the formula the objective used before the
heads owned their losses."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from tirdtrack.core.boxes import torch_box_giou, torch_box_iou
from tirdtrack.models.heads import CenterHead, CornerHead, ScoreHead, box_at_cells, decode_center
from tirdtrack.models.losses import (
    LossTargets,
    LossWeights,
    center_targets,
    focal_loss,
    gaussian_radius,
    gt_xyxy_clamped,
)

W = LossWeights()


def _targets(search_box: torch.Tensor, label: torch.Tensor) -> LossTargets:
    return LossTargets.from_batch({"search_box": search_box, "label": label})


def test_gt_clamped_to_crop() -> None:
    gt = gt_xyxy_clamped(torch.tensor([[-0.1, 0.2, 0.5, 1.0]]))
    torch.testing.assert_close(gt, torch.tensor([[0.0, 0.2, 0.4, 1.0]]))


def test_corner_loss_hand_values() -> None:
    # pred [0,0,0.5,0.5] vs gt [0.25,0.25,0.5,0.5] (xywh) = [0.25,0.25,0.75,0.75] (xyxy)
    # L1 = mean(|0-.25|,|0-.25|,|.5-.75|,|.5-.75|) = 0.25
    # IoU = 0.0625 / (0.25+0.25-0.0625) = 1/7; hull = 0.75^2 = 0.5625; union = 0.4375
    # GIoU = 1/7 - (0.5625-0.4375)/0.5625 = 1/7 - 2/9
    out = {"boxes_xyxy": torch.tensor([[0.0, 0.0, 0.5, 0.5]])}
    tg = _targets(torch.tensor([[0.25, 0.25, 0.5, 0.5]]), torch.ones(1))
    total, parts = CornerHead(8, 8).loss(out, tg, LossWeights(l1=5.0, giou=2.0))
    giou = 1 / 7 - 2 / 9
    assert parts["l1"].item() == pytest.approx(0.25, abs=1e-6)
    assert parts["giou"].item() == pytest.approx(1 - giou, abs=1e-6)
    assert total.item() == pytest.approx(5 * 0.25 + 2 * (1 - giou), abs=1e-5)
    assert parts["iou"].item() == pytest.approx(1 / 7, abs=1e-6)
    # other weights scale the parts: 1·0.25 + 3·(1 − GIoU)
    total, _ = CornerHead(8, 8).loss(out, tg, LossWeights(l1=1.0, giou=3.0))
    assert total.item() == pytest.approx(0.25 + 3 * (1 - giou), abs=1e-5)


def test_corner_loss_ignores_negatives_and_score_loss_is_bce() -> None:
    out = {
        "boxes_xyxy": torch.tensor([[0.1, 0.1, 0.4, 0.4], [0.0, 0.0, 1.0, 1.0]]),
        "score_logits": torch.tensor([2.0, -1.0]),
    }
    tg = _targets(torch.tensor([[0.1, 0.1, 0.3, 0.3], [0, 0, 0, 0]]), torch.tensor([1.0, 0.0]))
    _, parts = CornerHead(8, 8).loss(out, tg, W)
    assert parts["l1"].item() == pytest.approx(0.0, abs=1e-7)
    total, parts = ScoreHead(8).loss(out, tg, LossWeights(score=1.0))
    expect = (math.log1p(math.exp(-2.0)) + math.log1p(math.exp(-1.0))) / 2
    assert total.item() == pytest.approx(expect, abs=1e-6)
    assert set(parts) == {"score"}
    total, _ = ScoreHead(8).loss(out, tg, LossWeights(score=0.5))
    assert total.item() == pytest.approx(expect / 2, abs=1e-6)


def test_corner_loss_without_positives_is_a_connected_zero() -> None:
    pred = torch.rand(2, 4, requires_grad=True)
    tg = _targets(torch.rand(2, 4), torch.zeros(2))
    total, parts = CornerHead(8, 8).loss({"boxes_xyxy": pred}, tg, W)
    assert float(total.detach()) == 0.0 and set(parts) == {"l1", "giou"}
    total.backward()
    assert pred.grad is not None and float(pred.grad.abs().sum()) == 0.0


def test_gaussian_radius_meets_the_overlap_in_its_worst_case() -> None:
    h, w = torch.tensor([10.0, 4.0]), torch.tensor([10.0, 12.0])
    r = gaussian_radius(h, w, 0.7)
    shifted = (h - r) * (w - r) / (2 * h * w - (h - r) * (w - r))  # both corners moved by r
    shrunk = (h - 2 * r) * (w - 2 * r) / (h * w)
    grown = h * w / ((h + 2 * r) * (w + 2 * r))
    worst = torch.minimum(torch.minimum(shifted, shrunk), grown)
    assert bool((worst >= 0.7 - 1e-5).all())
    assert bool((torch.stack([shifted, shrunk, grown]).sub(0.7).abs().min(0).values < 1e-4).all())


def test_center_targets_hand_values() -> None:
    # box centre (0.45, 0.65) on a 10 × 10 grid: cell (row 6, col 4), offset (0.5, 0.5)
    gt = torch.tensor([[0.35, 0.45, 0.55, 0.85]])
    heat, row, col, offset = center_targets(gt, 10, 10)
    assert (int(row), int(col)) == (6, 4)
    torch.testing.assert_close(offset, torch.tensor([[0.5, 0.5]]))
    assert float(heat[0, 6, 4]) == 1.0 and float(heat.max()) == 1.0
    assert float(heat[0, 6, 5]) < 1.0 and float(heat[0, 0, 0]) < 1e-3


def test_focal_loss_hand_values() -> None:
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
    xyxy, _ = decode_center(logits, size, off)
    return {"center_logits": logits, "size_map": size, "offset_map": off, "boxes_xyxy": xyxy}


def test_center_loss_is_zero_for_a_perfect_prediction_and_counts_negatives() -> None:
    gt_xywh = torch.tensor([[0.3, 0.2, 0.2, 0.4], [0.5, 0.5, 0.3, 0.3]])
    gt_xyxy = torch.cat([gt_xywh[:, :2], gt_xywh[:, :2] + gt_xywh[:, 2:]], 1)
    out = _center_outputs(gt_xyxy)
    head = CenterHead(8, 8)
    total, parts = head.loss(out, _targets(gt_xywh, torch.tensor([1.0, 1.0])), W)
    assert float(parts["l1"]) < 1e-6 and float(parts["giou"]) < 1e-5
    assert float(parts["iou"]) > 1 - 1e-5 and float(total) < 1e-3
    # the second sample as a negative: its confident peak is now a false positive
    _, parts = head.loss(out, _targets(gt_xywh, torch.tensor([1.0, 0.0])), W)
    assert float(parts["focal"]) > 10.0


# -- parity with the objective's formula before the heads owned their losses ----------------------
# (written out here once, as it stood in train/objective.py, so a change in a head's loss shows)


def _old_formula(
    out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], stage: str
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    label = batch["label"].to(torch.float32)
    parts: dict[str, torch.Tensor] = {}
    if stage == "score":
        logits = out["score_logits"].reshape(-1).float()
        bce = F.binary_cross_entropy_with_logits(logits, label)
        return 1.0 * bce, {"score": bce}
    gt = gt_xyxy_clamped(batch["search_box"].float())
    pos = label > 0.5
    if "center_logits" in out:
        logits = out["center_logits"].float()
        heat, row, col, _ = center_targets(gt, *logits.shape[-2:])
        heat = heat * pos.reshape(-1, 1, 1).to(heat.dtype)
        focal = focal_loss(logits, heat, float(pos.sum()))
        parts["focal"] = focal
        total = 1.0 * focal
        if not bool(pos.any()):
            parts["l1"] = parts["giou"] = (logits.sum() * 0.0).detach()
            return total + out["size_map"].sum() * 0.0 + out["offset_map"].sum() * 0.0, parts
        pred = box_at_cells(
            out["size_map"].float()[pos], out["offset_map"].float()[pos], row[pos], col[pos]
        )
        target = gt[pos]
        l1 = F.l1_loss(pred, target)
        giou = (1.0 - torch_box_giou(pred, target)).mean()
        parts.update(l1=l1, giou=giou)
        parts["iou"] = torch_box_iou(out["boxes_xyxy"].float()[pos], target).mean()
        return total + 5.0 * l1 + 2.0 * giou, parts
    pred = out["boxes_xyxy"].float()
    if not bool(pos.any()):
        total = pred.sum() * 0.0
        return total, {"l1": total.detach(), "giou": total.detach()}
    pred, gt = pred[pos], gt[pos]
    l1 = F.l1_loss(pred, gt)
    giou = (1.0 - torch_box_giou(pred, gt)).mean()
    iou = torch_box_iou(pred, gt).mean()
    return 5.0 * l1 + 2.0 * giou, {"l1": l1, "giou": giou, "iou": iou}


def _fixed_batch(labels: list[float]) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(3)
    b = len(labels)
    xy = torch.rand(b, 2, generator=g) * 0.8 - 0.05  # some boxes partly outside the crop
    wh = torch.rand(b, 2, generator=g) * 0.4 + 0.05
    return {"search_box": torch.cat([xy, wh], 1), "label": torch.tensor(labels)}


def _leaf(x: torch.Tensor) -> torch.Tensor:
    return x.detach().clone().requires_grad_(True)


@pytest.mark.parametrize("labels", [[1.0, 0.0, 1.0, 1.0], [0.0, 0.0]])
def test_every_head_loss_equals_the_old_formula_bitwise(labels: list[float]) -> None:
    batch = _fixed_batch(labels)
    b = len(labels)
    g = torch.Generator().manual_seed(5)
    corner_out = {"boxes_xyxy": torch.rand(b, 4, generator=g).sort(1).values}
    logits = torch.randn(b, 6, 6, generator=g) * 3
    size = torch.rand(b, 2, 6, 6, generator=g)
    offset = torch.rand(b, 2, 6, 6, generator=g)
    center_out = {"center_logits": logits, "size_map": size, "offset_map": offset}
    center_out["boxes_xyxy"] = decode_center(logits, size, offset)[0]
    score_out = {"score_logits": torch.randn(b, generator=g) * 2}
    cases = [
        (CornerHead(8, 8), corner_out, "box"),
        (CenterHead(8, 8), center_out, "box"),
        (ScoreHead(8), score_out, "score"),
    ]
    for head, out, stage in cases:
        new_in = {k: _leaf(v) for k, v in out.items()}
        old_in = {k: _leaf(v) for k, v in out.items()}
        total, parts = head.loss(new_in, LossTargets.from_batch(batch), W)
        old_total, old_parts = _old_formula(old_in, batch, stage)
        assert torch.equal(total, old_total), type(head).__name__
        assert parts.keys() == old_parts.keys()
        assert all(torch.equal(parts[k], old_parts[k]) for k in parts)
        total.backward()
        old_total.backward()
        for k in out:
            a, o = new_in[k].grad, old_in[k].grad
            assert (a is None) == (o is None) and (a is None or torch.equal(a, o)), k

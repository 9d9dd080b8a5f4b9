"""Centre head: hand-decoded boxes, the window's tie-break, shapes through the whole network."""

from __future__ import annotations

import torch

from tirdtrack.models import build_model
from tirdtrack.models.heads import CenterHead, decode_center

from .models_tiny import inputs, tiny_config


def _maps(batch: int = 1, side: int = 5) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    logits = torch.full((batch, side, side), -5.0)
    size = torch.full((batch, 2, side, side), 0.1)
    offset = torch.full((batch, 2, side, side), 0.5)
    return logits, size, offset


def test_decode_reads_size_and_offset_at_the_peak() -> None:
    logits, size, offset = _maps()
    logits[0, 2, 3] = 3.0  # row 2, column 3
    size[0, :, 2, 3] = torch.tensor([0.2, 0.4])
    offset[0, :, 2, 3] = torch.tensor([0.25, 0.75])
    xyxy, peak = decode_center(logits, size, offset)
    # centre x = (3 + 0.25) / 5 = 0.65, y = (2 + 0.75) / 5 = 0.55; half sizes 0.1 and 0.2
    torch.testing.assert_close(xyxy, torch.tensor([[0.55, 0.35, 0.75, 0.75]]))
    assert float(peak) == 3.0


def test_window_prefers_the_peak_nearer_the_centre_and_reports_its_raw_logit() -> None:
    logits, size, offset = _maps()
    logits[0, 0, 0] = 2.0  # corner peak, slightly higher
    logits[0, 2, 2] = 1.9  # centre peak
    hann = torch.hann_window(7, periodic=False)[1:-1]
    window = hann[:, None] * hann[None, :]
    xyxy, _ = decode_center(logits, size, offset)
    assert float(xyxy[0, 0]) < 0.2  # without the window the corner wins
    xyxy, peak = decode_center(logits, size, offset, window)
    torch.testing.assert_close(xyxy[0, :2], torch.tensor([0.45, 0.45]))
    assert abs(float(peak) - 1.9) < 1e-6


def test_head_shapes_and_background_prior() -> None:
    head = CenterHead(32, 16)
    with torch.no_grad():
        logits, size, offset = head(torch.randn(3, 32, 6, 6))
    assert logits.shape == (3, 6, 6) and size.shape == offset.shape == (3, 2, 6, 6)
    assert float(size.min()) >= 0 and float(size.max()) <= 1
    # CenterNet's bias prior: an untrained map sits near sigmoid 0.01, not 0.5
    assert float(torch.sigmoid(logits).mean()) < 0.1


def test_tird_with_center_head_gives_boxes_maps_and_a_confidence() -> None:
    torch.manual_seed(0)
    net = build_model(
        tiny_config("tird_fast", "model.head.type=center", "model.head.score_head=false")
    )
    assert net.has_center_head and not net.has_score_head
    net.eval()
    out = net(inputs(net, net.template_size), inputs(net, net.search_size, seed=1))
    side = net.search_size // 16
    assert out["center_logits"].shape == (2, side, side)
    assert out["size_map"].shape == out["offset_map"].shape == (2, 2, side, side)
    assert out["boxes_xyxy"].shape == (2, 4) and out["score_logits"].shape == (2,)
    flat = out["center_logits"].reshape(2, -1)
    torch.testing.assert_close(out["score_logits"], flat.max(dim=1).values)


def test_unknown_head_type_is_refused_by_name() -> None:
    import pytest

    with pytest.raises(ValueError, match=r"model\.head\.type"):
        tiny_config("tird_fast", "model.head.type=centre")

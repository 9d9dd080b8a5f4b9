"""Backbones: FrozenBatchNorm2d numerics, stride-16 outputs, STARK's parameter counts."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from tirdtrack.models.backbone import BACKBONE_CHANNELS, FrozenBatchNorm2d, build_backbone


def test_frozen_bn_equals_eval_batchnorm_and_drops_counter() -> None:
    bn = nn.BatchNorm2d(4).eval()
    with torch.no_grad():
        bn.weight.copy_(torch.tensor([1.0, 2.0, 0.5, -1.0]))
        bn.bias.copy_(torch.tensor([0.0, 1.0, -1.0, 3.0]))
        bn.running_mean.copy_(torch.tensor([0.5, -0.5, 2.0, 0.0]))
        bn.running_var.copy_(torch.tensor([1.0, 4.0, 0.25, 9.0]))
    frozen = FrozenBatchNorm2d(4)
    frozen.load_state_dict(bn.state_dict())  # has num_batches_tracked: must be dropped, not fail
    x = torch.randn(2, 4, 3, 3)
    torch.testing.assert_close(frozen(x), bn(x))
    assert not list(frozen.parameters())  # buffers only
    # Hand value: channel 1, x = 1.5 → (1.5 + 0.5) / sqrt(4 + 1e-5) * 2 + 1 ≈ 3.0
    one = frozen(torch.full((1, 4, 1, 1), 1.5))[0, 1, 0, 0].item()
    assert abs(one - 3.0) < 1e-4


# resnet101 shares resnet50's code path and takes 2 s to build.
@pytest.mark.parametrize("name", sorted(set(BACKBONE_CHANNELS) - {"resnet101"}))
def test_stride_16_and_channels(name: str) -> None:
    bb = build_backbone(name)
    out = bb(torch.zeros(1, 3, 64, 96))
    assert out.shape == (1, BACKBONE_CHANNELS[name], 4, 6)


def test_resnet50_matches_stark_counts_and_trainable_layers() -> None:
    bb = build_backbone("resnet50", ("layer2", "layer3"))
    assert sum(p.numel() for p in bb.parameters()) == 8_512_704  # stark.md §4.2
    assert sum(p.numel() for p in bb.parameters() if p.requires_grad) == 8_290_304
    names = {n for n, _ in bb.named_parameters()}
    assert not any(n.startswith("body.layer4") for n in names)
    assert all(
        isinstance(m, FrozenBatchNorm2d) for m in bb.modules() if "BatchNorm" in type(m).__name__
    )


def test_trainable_all_none_and_plain_bn() -> None:
    bb = build_backbone("mobilenet_v3_small", ("all",), frozen_bn=False)
    assert all(p.requires_grad for p in bb.parameters())
    assert any(isinstance(m, nn.BatchNorm2d) for m in bb.modules())
    frozen = build_backbone("resnet18", ())
    assert not any(p.requires_grad for p in frozen.parameters())
    with pytest.raises(ValueError, match="unknown backbone"):
        build_backbone("vgg16")


def test_frozen_bn_matches_torchvision_peer() -> None:
    from torchvision.ops import FrozenBatchNorm2d as PeerFrozenBN

    ours, peer = FrozenBatchNorm2d(8), PeerFrozenBN(8)
    g = torch.Generator().manual_seed(0)
    state = {
        "weight": torch.randn(8, generator=g),
        "bias": torch.randn(8, generator=g),
        "running_mean": torch.randn(8, generator=g),
        "running_var": torch.rand(8, generator=g) + 0.1,
    }
    ours.load_state_dict(state)
    peer.load_state_dict(state)
    x = torch.randn(2, 8, 5, 5, generator=g)
    torch.testing.assert_close(ours(x), peer(x))

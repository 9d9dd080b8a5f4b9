"""Backbone trunks truncated to stride 16, with frozen BatchNorm and a choice of trainable layers.

ResNets follow STARK (stark.md §1.1): torchvision's ResNet ("v1.5", stride on the 3×3 conv) cut
after ``layer3`` (no layer4 / avgpool / fc), every BatchNorm a ``FrozenBatchNorm2d``. The light
trunks for the CPU real-time family are torchvision MobileNetV3-small / -large cut at their last
stride-16 block, or NanoTrack's variant of -small (``models/nanotrack.py``, real-tracking weights).
Every trunk keeps its layers under ``body`` with torchvision's own names, so an ImageNet state dict
from torchvision maps by prefixing ``body.`` and an official STARK backbone by stripping
``backbone.0.``. Models are always built with ``weights=None``: nothing is downloaded, pretrained
weights come in through ``tirdtrack.models.transfer``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import torch
from torch import nn
from torchvision import models as tvm

from tirdtrack.config.model import BACKBONE_STRIDES

from .nanotrack import NANOTRACK_TRUNKS, NanoTrackTrunk

__all__ = ["BACKBONE_CHANNELS", "Backbone", "FrozenBatchNorm2d", "build_backbone"]

#: Output channels at stride 16 of each trunk.
BACKBONE_CHANNELS = {
    "resnet18": 256,
    "resnet34": 256,
    "resnet50": 1024,
    "resnet101": 1024,
    "mobilenet_v3_small": 48,
    "mobilenet_v3_large": 112,
    "nanotrack": 48,
    "nanotrack_v3": 96,
}
# torchvision MobileNetV3 ``features`` indices: blocks up to these (exclusive) run at stride <= 16.
_MOBILENET_CUT = {"mobilenet_v3_small": 9, "mobilenet_v3_large": 13}


class FrozenBatchNorm2d(nn.Module):
    """BatchNorm2d with fixed statistics and affine terms, all stored as buffers (DETR / STARK).

    ``y = x * w * rsqrt(var + eps) + (b - mean * w * rsqrt(var + eps))``. Loading a state dict from
    an ordinary BatchNorm drops its ``num_batches_tracked``.
    """

    def __init__(self, num_features: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.eps = eps
        self.register_buffer("weight", torch.ones(num_features))
        self.register_buffer("bias", torch.zeros(num_features))
        self.register_buffer("running_mean", torch.zeros(num_features))
        self.register_buffer("running_var", torch.ones(num_features))

    def _load_from_state_dict(self, state_dict: dict[str, Any], prefix: str, *args: Any) -> None:
        state_dict.pop(prefix + "num_batches_tracked", None)
        super()._load_from_state_dict(state_dict, prefix, *args)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        scale = self.weight * (self.running_var + self.eps).rsqrt()
        shift = self.bias - self.running_mean * scale
        return x * scale.reshape(1, -1, 1, 1) + shift.reshape(1, -1, 1, 1)

    def extra_repr(self) -> str:
        return f"{self.weight.shape[0]}, eps={self.eps}"


class _ResNetBody(nn.Module):
    """torchvision ResNet stem + layer1..layer3 under their torchvision names."""

    def __init__(self, net: tvm.ResNet) -> None:
        super().__init__()
        self.conv1, self.bn1, self.relu, self.maxpool = net.conv1, net.bn1, net.relu, net.maxpool
        self.layer1, self.layer2, self.layer3 = net.layer1, net.layer2, net.layer3

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        return self.layer3(self.layer2(self.layer1(x)))


class Backbone(nn.Module):
    """A trunk: ``(B, 3, H, W)`` float32 → ``(B, out_channels, H/stride, W/stride)``; ``stride``
    is the trunk's entry of ``config.model.BACKBONE_STRIDES`` (16 for every trunk here)."""

    def __init__(self, body: nn.Module, out_channels: int, name: str) -> None:
        super().__init__()
        self.body = body
        self.out_channels = out_channels
        self.name = name
        self.stride = BACKBONE_STRIDES[name]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


def _set_trainable(body: nn.Module, trainable: Sequence[str]) -> None:
    # STARK hard-codes "layer2"/"layer3"; a prefix list generalises it to any trunk.
    train_all = "all" in trainable
    for name, param in body.named_parameters():
        keep = train_all or any(name == p or name.startswith(p + ".") for p in trainable)
        param.requires_grad_(keep)


def build_backbone(
    name: str, trainable: Sequence[str] = ("layer2", "layer3"), frozen_bn: bool = True
) -> Backbone:
    """Build a randomly initialised stride-16 trunk (no download).

    Args:
        name: a key of ``BACKBONE_CHANNELS``.
        trainable: parameter-name prefixes inside the trunk that train (``("all",)`` = all).
        frozen_bn: replace every BatchNorm by ``FrozenBatchNorm2d``.
    """
    if name.startswith("resnet"):
        norm = FrozenBatchNorm2d if frozen_bn else nn.BatchNorm2d
        net = getattr(tvm, name)(weights=None, norm_layer=norm)
        body: nn.Module = _ResNetBody(net)
    elif name in NANOTRACK_TRUNKS:
        # NanoTrack's d-li14 MobileNetV3 (BN eps 1e-5, SE before the depthwise activation)
        body = NanoTrackTrunk(name, FrozenBatchNorm2d if frozen_bn else nn.BatchNorm2d)
    elif name in _MOBILENET_CUT:
        # torchvision's MobileNetV3 uses BN eps 1e-3; keep it so ImageNet weights stay exact.
        norm = partial(FrozenBatchNorm2d if frozen_bn else nn.BatchNorm2d, eps=0.001)
        net = getattr(tvm, name)(weights=None, norm_layer=norm)
        body = nn.Sequential(*list(net.features.children())[: _MOBILENET_CUT[name]])
    else:
        raise ValueError(f"unknown backbone {name!r}; expected one of {sorted(BACKBONE_CHANNELS)}")
    _set_trainable(body, trainable)
    return Backbone(body, BACKBONE_CHANNELS[name], name)

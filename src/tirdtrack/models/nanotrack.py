"""NanoTrack's MobileNetV3-Small trunk, computed exactly as the original, and its weight import.

NanoTrack (HonglinChu/SiamTrackers, Apache-2.0; `../shared/models/nanotrack/README.md`) is a small
Siamese tracker trained on real RGB tracking video (GOT-10k). Its trunk is the MobileNetV3-Small 1.0
of the d-li14 implementation cut at stride 16, which differs from torchvision's in two ways that
change every output (README: cosine 0.83–0.92 in stock torchvision blocks, ~3e-5 with both fixed):

* BatchNorm eps 1e-5 (torchvision: 1e-3);
* in the expansion blocks, squeeze-excitation runs on the depthwise output *before* its
  activation (torchvision: after it).

The layout is kept name for name (``features.N.conv.j``, SE as ``fc.0``/``fc.2`` Linear layers), so
the checkpoint's ``backbone.*`` tensors load by stripping that prefix. Two cuts exist:

* ``nanotrack`` — blocks ``features.0``–``features.8``, 48 channels (NanoTrack v1 and v2);
* ``nanotrack_v3`` — ``features.0``–``features.9``, 96 channels, block 9's depthwise
  convolution at stride 1 instead of 2 (so the output stays at stride 16).

Inputs as NanoTrack feeds them: 0–255 images without mean/std normalisation (BGR order; a grey
thermal image is the same in every order). :func:`init_grey_adapter` makes a fresh adaptation layer
start out as that grey → 0–255 replication, so the pretrained trunk first sees what it was trained
on and the adapter learns from there.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import torch
from torch import nn

__all__ = [
    "NANOTRACK_TRUNKS",
    "NanoTrackTrunk",
    "init_grey_adapter",
    "read_nanotrack_trunk",
]

log = logging.getLogger(__name__)

#: d-li14 MobileNetV3-Small rows: kernel, expansion size, output channels, SE, hard-swish, stride
_SMALL_ROWS = (
    (3, 16, 16, True, False, 2),
    (3, 72, 24, False, False, 2),
    (3, 88, 24, False, False, 1),
    (5, 96, 40, True, True, 2),
    (5, 240, 40, True, True, 1),
    (5, 240, 40, True, True, 1),
    (5, 120, 48, True, True, 1),
    (5, 144, 48, True, True, 1),
    (5, 288, 96, True, True, 2),
)
#: trunk name → (number of inverted-residual rows used, output channels, row strides overridden)
NANOTRACK_TRUNKS: dict[str, tuple[int, int, dict[int, int]]] = {
    "nanotrack": (8, 48, {}),
    # v3 keeps block 9 (row 8) but at stride 1: 96 channels, still stride 16 overall
    "nanotrack_v3": (9, 96, {8: 1}),
}

_BN_EPS = 1e-5


def _divisible8(v: float) -> int:
    """Round to the nearest multiple of 8, never below 90 % of ``v`` (MobileNet's rule)."""
    out = max(8, int(v + 4) // 8 * 8)
    return out + 8 if out < 0.9 * v else out


class _HardSigmoid(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.relu6(x + 3.0) / 6.0


class _HardSwish(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * (nn.functional.relu6(x + 3.0) / 6.0)


class _SqueezeExcite(nn.Module):
    """Global average → Linear → ReLU → Linear → hard sigmoid, rescaling the channels."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        hidden = _divisible8(channels // 4)
        self.fc = nn.Sequential(
            nn.Linear(channels, hidden),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, channels),
            _HardSigmoid(),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        w = self.fc(x.mean(dim=(2, 3)))
        return x * w[:, :, None, None]


def _bn(channels: int, norm: type[nn.Module]) -> nn.Module:
    return norm(channels, eps=_BN_EPS)


class _InvertedResidual(nn.Module):
    """One d-li14 block; ``conv`` holds the layers under the original indices."""

    def __init__(
        self,
        inp: int,
        hidden: int,
        out: int,
        kernel: int,
        stride: int,
        se: bool,
        hswish: bool,
        norm: type[nn.Module],
    ) -> None:
        super().__init__()
        self.residual = stride == 1 and inp == out
        pad = (kernel - 1) // 2

        def act() -> nn.Module:
            return _HardSwish() if hswish else nn.ReLU(inplace=True)

        if inp == hidden:
            # no expansion: depthwise → BN → act → SE → project
            layers = [
                nn.Conv2d(hidden, hidden, kernel, stride, pad, groups=hidden, bias=False),
                _bn(hidden, norm),
                act(),
                _SqueezeExcite(hidden) if se else nn.Identity(),
                nn.Conv2d(hidden, out, 1, bias=False),
                _bn(out, norm),
            ]
        else:
            # expand → BN → act → depthwise → BN → SE (before the activation) → act → project
            layers = [
                nn.Conv2d(inp, hidden, 1, bias=False),
                _bn(hidden, norm),
                act(),
                nn.Conv2d(hidden, hidden, kernel, stride, pad, groups=hidden, bias=False),
                _bn(hidden, norm),
                _SqueezeExcite(hidden) if se else nn.Identity(),
                act(),
                nn.Conv2d(hidden, out, 1, bias=False),
                _bn(out, norm),
            ]
        self.conv = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv(x)
        return x + y if self.residual else y


class NanoTrackTrunk(nn.Module):
    """``(B, 3, H, W)`` 0–255 images → ``(B, C, ⌈H/16⌉, ⌈W/16⌉)``; ``C`` = 48 or 96.

    Args:
        name: a key of :data:`NANOTRACK_TRUNKS`.
        norm: the BatchNorm class (``nn.BatchNorm2d``, or a frozen one taking ``eps``).
    """

    def __init__(self, name: str = "nanotrack", norm: type[nn.Module] = nn.BatchNorm2d) -> None:
        super().__init__()
        if name not in NANOTRACK_TRUNKS:
            raise ValueError(
                f"unknown NanoTrack trunk {name!r}; expected {sorted(NANOTRACK_TRUNKS)}"
            )
        rows, self.out_channels, strides = NANOTRACK_TRUNKS[name]
        layers: list[nn.Module] = [
            nn.Sequential(nn.Conv2d(3, 16, 3, 2, 1, bias=False), _bn(16, norm), _HardSwish())
        ]
        inp = 16
        for i, (k, hidden, out, se, hs, stride) in enumerate(_SMALL_ROWS[:rows]):
            layers.append(
                _InvertedResidual(inp, hidden, out, k, strides.get(i, stride), se, hs, norm)
            )
            inp = out
        self.features = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features(x)


def _load_nanotrack_file(path: Path) -> dict[str, torch.Tensor]:
    # The checkpoints hold NumPy scalars in their optimiser state; admit exactly those types to
    # the weights-only unpickler (no code runs), and map the CUDA storages to the CPU.
    core = getattr(np, "_core", None) or np.core
    safe: list = [
        (core.multiarray.scalar, "numpy.core.multiarray.scalar"),
        np.dtype,
        type(np.dtype(np.float64)),
        type(np.dtype(np.int64)),
    ]
    try:
        with torch.serialization.safe_globals(safe):
            obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a bad file; name the file
        raise ValueError(f"{path}: cannot read NanoTrack checkpoint: {exc}") from exc
    state = obj.get("state_dict") if isinstance(obj, dict) else None
    if not isinstance(state, dict):
        raise ValueError(f"{path}: not a NanoTrack checkpoint (no 'state_dict')")
    return state


def read_nanotrack_trunk(path: str | Path) -> tuple[dict[str, torch.Tensor], str]:
    """The trunk tensors of a NanoTrack checkpoint (``backbone.`` stripped) and its trunk name.

    The trunk name is ``nanotrack_v3`` when block 9 is present, else ``nanotrack``.

    Raises:
        FileNotFoundError: no such file.
        ValueError: unreadable, or no ``backbone.*`` tensors.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"NanoTrack checkpoint not found: {path}")
    state = _load_nanotrack_file(path)
    trunk = {
        k[len("backbone.") :]: v
        for k, v in state.items()
        if k.startswith("backbone.") and isinstance(v, torch.Tensor)
    }
    if not trunk:
        raise ValueError(f"{path}: no 'backbone.*' tensors: not a NanoTrack checkpoint")
    name = "nanotrack_v3" if any(k.startswith("features.9.") for k in trunk) else "nanotrack"
    return trunk, name


@torch.no_grad()
def init_grey_adapter(adapter: nn.Module, scale: float = 255.0) -> None:
    """Make a fresh :class:`~tirdtrack.models.net.AdaptationLayer` start as grey replication.

    Hidden channel 0 of the 3×3 conv copies the (non-negative, encoded) input pixel, the ReLU
    passes it, and the 1×1 conv writes ``scale ×`` it into all three outputs: the trunk first sees
    the grey image in NanoTrack's 0–255 range. The other hidden channels keep their random weights
    (so they receive gradients) but start with no say in the output.
    """
    conv1, conv2 = adapter.conv1, adapter.conv2
    k = conv1.kernel_size[0] // 2
    conv1.weight[0].zero_()
    conv1.weight[0, 0, k, k] = 1.0
    conv1.bias[0] = 0.0
    conv2.weight.zero_()
    conv2.weight[:, 0, 0, 0] = scale
    conv2.bias.zero_()

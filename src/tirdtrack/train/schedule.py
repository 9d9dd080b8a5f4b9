"""Learning-rate schedule (paper §IV-E): linear warm-up, then cosine annealing, per iteration.

``lr(it) = base · f(it)`` with, for ``W`` warm-up and ``T`` total iterations,

- ``f = (it + 1) / W`` for ``it < W`` (the first step already moves: ``f(0) = 1/W``),
- ``f = m + (1 − m) · ½ (1 + cos(π · (it − W) / (T − W)))`` afterwards,

where ``m`` is ``min_lr_ratio``; the same ``f`` scales every parameter group, so the backbone
group stays at k · base throughout. Stepping per iteration rather than per epoch keeps warm-up
smooth when an epoch is long.
"""

from __future__ import annotations

import math

import torch
from torch.optim.lr_scheduler import LambdaLR

__all__ = ["WarmupCosine", "build_scheduler", "lr_factor"]


def lr_factor(it: int, total_iters: int, warmup_iters: int, min_lr_ratio: float = 0.0) -> float:
    """The schedule factor ``f(it)`` (see the module docstring)."""
    if warmup_iters > 0 and it < warmup_iters:
        return (it + 1) / warmup_iters
    span = max(total_iters - warmup_iters, 1)
    progress = min(max(it - warmup_iters, 0) / span, 1.0)
    return min_lr_ratio + (1.0 - min_lr_ratio) * 0.5 * (1.0 + math.cos(math.pi * progress))


class WarmupCosine:
    """Picklable callable for ``LambdaLR`` (its ``__dict__`` goes into the scheduler state)."""

    def __init__(self, total_iters: int, warmup_iters: int, min_lr_ratio: float = 0.0) -> None:
        self.total_iters = int(total_iters)
        self.warmup_iters = int(warmup_iters)
        self.min_lr_ratio = float(min_lr_ratio)

    def __call__(self, it: int) -> float:
        return lr_factor(it, self.total_iters, self.warmup_iters, self.min_lr_ratio)


def build_scheduler(
    optimizer: torch.optim.Optimizer,
    epochs: int,
    iters_per_epoch: int,
    warmup_epochs: float,
    min_lr_ratio: float = 0.0,
) -> LambdaLR:
    """Warm-up + cosine over ``epochs × iters_per_epoch`` iterations; ``step()`` per iteration."""
    total = epochs * iters_per_epoch
    warmup = round(warmup_epochs * iters_per_epoch)
    return LambdaLR(optimizer, WarmupCosine(total, warmup, min_lr_ratio))

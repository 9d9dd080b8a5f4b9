"""What the trainer and its hooks share: the process's place in a job, devices, AMP, cross-rank
sums, and the names inside a run directory.

Kept apart from ``trainer.py`` so ``hooks.py`` can use it without importing the trainer (the
trainer imports the hooks to build its default list).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist

__all__ = [
    "BEST_NAME",
    "CHECKPOINT_DIR",
    "FINAL_NAME",
    "METRICS_NAME",
    "DistInfo",
    "amp_dtype",
    "checkpoint_path",
    "resolve_device",
    "sum_across_ranks",
    "to_channels_last",
    "to_device",
]

CHECKPOINT_DIR = "checkpoints"
BEST_NAME = "best.pt"
FINAL_NAME = "final.pt"
METRICS_NAME = "metrics.jsonl"


@dataclass(frozen=True)
class DistInfo:
    """This process's place in a (possibly single-process) job."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def checkpoint_path(run_dir: Path, epoch: int) -> Path:
    """``run_dir/checkpoints/epoch_NNNN.pt`` of ``epoch`` (1-based, the epochs done)."""
    return Path(run_dir) / CHECKPOINT_DIR / f"epoch_{epoch:04d}.pt"


def resolve_device(name: str, local_rank: int = 0) -> torch.device:
    """``"auto"`` → this process's CUDA device if there is one, else the CPU."""
    if name == "auto":
        return (
            torch.device(f"cuda:{local_rank}") if torch.cuda.is_available() else torch.device("cpu")
        )
    return torch.device(name)


def amp_dtype(amp: str, device: torch.device) -> torch.dtype | None:
    """The autocast dtype for ``train.amp`` on ``device``; ``None`` = full precision."""
    if amp == "off":
        return None
    if amp == "auto":
        if device.type != "cuda":
            return None
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    return torch.bfloat16 if amp == "bf16" else torch.float16


def to_device(batch: Any, device: torch.device) -> Any:
    """Tensors, and tensors inside (nested) dicts, moved to ``device``; anything else as is."""
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, dict):
        return {k: to_device(v, device) for k, v in batch.items()}
    return batch


def to_channels_last(batch: Any) -> Any:
    """4-D tensors (image batches), also inside (nested) dicts, in channels-last memory; the
    rest as is (values unchanged, only the layout)."""
    if isinstance(batch, torch.Tensor):
        return batch.contiguous(memory_format=torch.channels_last) if batch.dim() == 4 else batch
    if isinstance(batch, dict):
        return {k: to_channels_last(v) for k, v in batch.items()}
    return batch


def sum_across_ranks(values: list[float], info: DistInfo, device: torch.device) -> list[float]:
    """``values`` summed element-wise over every process of the job (float64; as is alone)."""
    t = torch.tensor(values, dtype=torch.float64)
    if info.distributed:
        t = t.to(device)
        dist.all_reduce(t)
        t = t.cpu()
    return [float(v) for v in t.tolist()]

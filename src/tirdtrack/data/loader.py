"""Batches: an index sampler that shards one epoch over processes, and the DataLoader builder.

Samples are already random (each index draws its own frames), so the loader never shuffles; it
only decides which indices each process takes. Process ``r`` of ``R`` takes ``r, r + R, …`` of
the epoch's ``0 … N−1`` (``N`` rounded down to a whole number of global batches), so the set of
samples in an epoch and the content of global batch ``k`` do not depend on the process count.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from torch.utils.data import DataLoader, Dataset, Sampler

__all__ = ["ShardSampler", "build_loader"]


class ShardSampler(Sampler[int]):
    """Indices ``rank, rank + world, …`` of ``range(n)``, ``n`` cut to whole global batches.

    Args:
        n: samples in the epoch.
        batch_size: per-process batch size.
        rank, world_size: this process and the process count.
        drop_last: drop the final partial global batch (training); ``False`` keeps every index
            (validation; the last batches may then be uneven across processes).
    """

    def __init__(
        self, n: int, batch_size: int, rank: int = 0, world_size: int = 1, drop_last: bool = True
    ) -> None:
        if not 0 <= rank < world_size:
            raise ValueError(f"shard sampler: rank {rank} outside world of {world_size}")
        per_step = batch_size * world_size
        total = (n // per_step) * per_step if drop_last else n
        if total == 0:
            raise ValueError(
                f"shard sampler: {n} samples < one global batch ({batch_size} × {world_size})"
            )
        self.indices = list(range(rank, total, world_size))

    def __iter__(self) -> Iterator[int]:
        return iter(self.indices)

    def __len__(self) -> int:
        return len(self.indices)


def _worker_init(worker_id: int) -> None:
    # Every sample seeds its own generator; this only keeps each worker's math libraries
    # single-threaded so workers do not oversubscribe the cores.
    torch.set_num_threads(1)


def build_loader(
    dataset: Dataset,
    batch_size: int,
    num_workers: int = 0,
    rank: int = 0,
    world_size: int = 1,
    drop_last: bool = True,
    pin_memory: bool = False,
) -> DataLoader:
    """A ``DataLoader`` over this process's shard of ``dataset``.

    Workers are not persistent, so a ``dataset.set_epoch(e)`` made before iterating reaches
    them (they copy the dataset when each epoch's iteration starts).
    """
    sampler = ShardSampler(len(dataset), batch_size, rank, world_size, drop_last)  # type: ignore[arg-type]
    return DataLoader(
        dataset,
        batch_size=batch_size,
        sampler=sampler,
        num_workers=num_workers,
        drop_last=drop_last,
        pin_memory=pin_memory,
        worker_init_fn=_worker_init if num_workers > 0 else None,
        persistent_workers=False,
    )

"""Shared pieces of the training tests: tiny model overrides and a synthetic dataset 'simulator'."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from tirdtrack.config.schema import DatasetSpec
from tirdtrack.data import PairDataset, model_pair_dataset, synthetic_dataset
from tirdtrack.io import write_dataset_list, write_sequence

#: --set overrides that shrink any experiment config to a model that trains in milliseconds.
TINY = (
    "model.template_size=32",
    "model.search_size=64",
    "model.backbone.name=mobilenet_v3_small",
    "model.backbone.trainable=[all]",
    "model.backbone.frozen_bn=false",
    "model.transformer.d_model=32",
    "model.transformer.nhead=2",
    "model.transformer.enc_layers=1",
    "model.transformer.dec_layers=1",
    "model.transformer.dim_feedforward=64",
    "model.head.channels=16",
    "train.batch_size=2",
    "train.samples_per_epoch=2",
    "train.epochs=1",
    "train.warmup_epochs=0",
    "train.val_samples=2",
    "train.val_ao_sequences=1",
    "train.progress=false",
    "train.tensorboard=false",
    "data.num_workers=0",
    "data.max_gap=5",
)


def write_synthetic(spec: DatasetSpec, out_dir: Path) -> None:
    """Stand-in for the simulator: 3 short synthetic sequences written in the project format."""
    offset = 0 if spec.sim_suite == "train" else 100
    seqs = synthetic_dataset(
        3, seed=spec.sim_seed + offset, n_frames=10, width=64, height=48, absent=(7,)
    )
    for s in seqs:
        idx = range(len(s))
        write_sequence(
            out_dir / s.name,
            s.meta,
            s.gt_xywh,
            tir=(s.load("tir", i) for i in idx),
            depth_m=(s.load("depth", i) for i in idx),
            rgb=(s.load("rgb", i) for i in idx),
        )
    write_dataset_list(out_dir, [s.name for s in seqs])


def synthetic_pairs(cfg, model, n: int = 4, seed: int = 1, train: bool = True) -> PairDataset:  # type: ignore[no-untyped-def]
    """``n`` pairs for ``model`` (its geometry and modalities) from two small synthetic sequences
    (96x72, 12 frames), the experiment ``cfg``'s data settings and encoding."""
    seqs = synthetic_dataset(2, n_frames=12, width=96, height=72)
    return model_pair_dataset(cfg.data, model, cfg.model.encoding, [seqs], [1.0], n, seed, train)


@pytest.fixture(autouse=True)
def _few_threads() -> None:
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny() -> tuple[str, ...]:
    """The :data:`TINY` overrides."""
    return TINY


@pytest.fixture(scope="session")
def sim_generator():  # type: ignore[no-untyped-def]
    """:func:`write_synthetic`, as a ``SimGenerator``."""
    return write_synthetic

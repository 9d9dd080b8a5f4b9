"""``build_pair_dataset``: the one map from ``DataConfig`` to the pair pipeline's arguments."""

from __future__ import annotations

from collections.abc import Sequence as SequenceABC

from tirdtrack.config.schema import DataConfig
from tirdtrack.core.modality import InputEncoding
from tirdtrack.core.sequence import Sequence

from .pairs import CropGeometry, PairDataset
from .sampler import PairSampler

__all__ = ["build_pair_dataset"]


def build_pair_dataset(
    cfg: DataConfig,
    datasets: SequenceABC[SequenceABC[Sequence]],
    weights: SequenceABC[float],
    geometry: CropGeometry,
    modalities: tuple[str, ...],
    encoding: InputEncoding,
    samples: int,
    seed: int,
    train: bool = True,
    negative_prob: float | None = None,
    optional: tuple[str, ...] = (),
) -> PairDataset:
    """A :class:`PairDataset` for training (jitter + augmentation) or validation (jitter only).

    Validation keeps the search jitter (without it the target always sits at the crop centre and
    the score says nothing) but no augmentation, and callers keep its epoch fixed so every
    validation pass sees the same samples.
    """
    sampler = PairSampler(
        datasets,
        weights,
        max_gap=cfg.max_gap,
        num_templates=geometry.num_templates,
        negative_prob=cfg.negative_prob if negative_prob is None else negative_prob,
        min_visible=cfg.min_visible,
        distractor_prob=cfg.distractor_prob if train else 0.0,
    )
    return PairDataset(
        sampler,
        geometry,
        modalities,
        encoding,
        samples_per_epoch=samples,
        seed=seed,
        search_jitter=cfg.search_jitter,
        template_jitter=cfg.template_jitter,
        augment=cfg.augment if train else None,
        max_resample=cfg.max_resample,
        optional=optional,
    )

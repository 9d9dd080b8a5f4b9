"""``build_pair_dataset``: the one map from ``DataConfig`` to the pair pipeline's arguments;
``model_pair_dataset``: the same for a model, whose crop geometry and modalities it reads."""

from __future__ import annotations

from collections.abc import Sequence as SequenceABC
from typing import Any

from tirdtrack.config.schema import DataConfig
from tirdtrack.core.modality import InputEncoding
from tirdtrack.core.sequence import Sequence

from .pairs import CropGeometry, PairDataset
from .sampler import PairSampler

__all__ = ["build_pair_dataset", "model_pair_dataset", "required_modalities"]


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


def required_modalities(model: Any) -> tuple[str, ...]:
    """The model's modalities a sequence must have (``modalities`` less ``optional_modalities``)."""
    optional = tuple(getattr(model, "optional_modalities", ()))
    return tuple(m for m in model.modalities if m not in optional)


def model_pair_dataset(
    cfg: DataConfig,
    model: Any,
    encoding: InputEncoding,
    datasets: SequenceABC[SequenceABC[Sequence]],
    weights: SequenceABC[float],
    samples: int,
    seed: int,
    train: bool = True,
    negative_prob: float | None = None,
) -> PairDataset:
    """:func:`build_pair_dataset` for ``model``: its crop geometry, its modalities in its order
    and its optional ones (sequences may lack those; their crops are then flagged absent)."""
    return build_pair_dataset(
        cfg,
        datasets,
        weights,
        CropGeometry.from_model(model),
        tuple(model.modalities),
        encoding,
        samples,
        seed,
        train=train,
        negative_prob=negative_prob,
        optional=tuple(getattr(model, "optional_modalities", ())),
    )

"""Training-time data pipeline: datasets → pair sampler → joint crops → augmentation → batches.

``load_datasets`` opens the configured datasets; ``build_pair_dataset`` turns them into a
deterministic (seed, epoch, index) pair dataset; ``build_loader`` shards it over processes.
"""

from .augment import augment_depth, augment_rgb, augment_tir, flip_box_xywh_norm
from .build import build_pair_dataset, model_pair_dataset, required_modalities
from .loader import ShardSampler, build_loader
from .pairs import CropGeometry, PairDataset, SampleRejectedError
from .sampler import PairSampler, SampleSpec, sample_rng
from .sources import SimGenerator, load_datasets, open_dataset
from .synthetic import synthetic_dataset, synthetic_sequence

__all__ = [
    "CropGeometry",
    "PairDataset",
    "PairSampler",
    "SampleRejectedError",
    "SampleSpec",
    "ShardSampler",
    "SimGenerator",
    "augment_depth",
    "augment_rgb",
    "augment_tir",
    "build_loader",
    "build_pair_dataset",
    "flip_box_xywh_norm",
    "load_datasets",
    "model_pair_dataset",
    "open_dataset",
    "required_modalities",
    "sample_rng",
    "synthetic_dataset",
    "synthetic_sequence",
]

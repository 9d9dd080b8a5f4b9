"""Training: objective, optimiser groups, warm-up + cosine schedule, trainer (AMP, DDP, resume)
and its hooks (validation, checkpoints, logs, early stop).

``train(cfg, ...)`` runs one stage (what ``tirdtrack train`` calls); the pieces are public for
tests and for other loops: ``Objective``, ``build_optimizer`` / ``param_groups``,
``build_scheduler`` / ``lr_factor``, ``Trainer``, ``Hook`` (and ``tirdtrack.train.hooks``).
"""

from .curves import plot_learning_curves, read_metrics
from .hooks import Hook
from .objective import Objective, gt_xyxy_clamped
from .optim import build_optimizer, check_param_groups, freeze_for_stage, param_groups
from .run import INIT_KINDS, apply_init, parse_init, setup_distributed, train
from .schedule import WarmupCosine, build_scheduler, lr_factor
from .trainer import (
    DistInfo,
    Trainer,
    TrainResult,
    latest_checkpoint,
    make_run_dir,
    write_resolved_config,
)

__all__ = [
    "INIT_KINDS",
    "DistInfo",
    "Hook",
    "Objective",
    "TrainResult",
    "Trainer",
    "WarmupCosine",
    "apply_init",
    "build_optimizer",
    "build_scheduler",
    "check_param_groups",
    "freeze_for_stage",
    "gt_xyxy_clamped",
    "latest_checkpoint",
    "lr_factor",
    "make_run_dir",
    "param_groups",
    "parse_init",
    "plot_learning_curves",
    "read_metrics",
    "setup_distributed",
    "train",
    "write_resolved_config",
]

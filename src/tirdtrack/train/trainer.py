"""The trainer: epochs of pair batches, AMP, DDP, exact resume; everything else is a hook.

One code path runs on a CPU, one GPU, or many processes under ``torchrun`` (DDP; NCCL on GPUs,
gloo on CPUs). Exactness of resume rests on three facts: every sample is a pure function of
``(seed, epoch, index)`` (``tirdtrack.data``); the torch RNG (dropout) is re-seeded at the start
of every epoch from ``(seed, epoch, rank)``; checkpoints are written at epoch ends and hold the
model, optimiser, scheduler and AMP scaler states with the epoch and iteration counters. A run
killed after epoch ``e`` and resumed therefore ends with the same weights as one never stopped.

Validation, checkpoints, logs and early stopping are :mod:`~tirdtrack.train.hooks`, called by
``fit`` around the epochs; ``default_hooks`` builds them from the ``train`` section.

Run directory (``make_run_dir``; auto-numbered ``<root>/<name>-NNN``)::

    config.yaml       the resolved experiment config
    train.log         the log of rank 0
    metrics.jsonl     one JSON line per epoch (loss parts, lr per group, validation)  MetricsLog
    tb/               TensorBoard scalars                                             TensorBoard
    checkpoints/      epoch_NNNN.pt, the last ``keep_last`` kept                PeriodicCheckpoint
    final.pt          the weights after the last epoch (or an early stop)
    best.pt           the checkpoint of the best validation so far (``keep_best``; ``val/ao``
                      where the tracker ran, else ``val/iou``): selection on val, never on
                      test                                                         BestCheckpoint
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from tirdtrack.config.loader import dump_config
from tirdtrack.config.schema import ExperimentConfig
from tirdtrack.core.sequence import Sequence
from tirdtrack.data.loader import build_loader
from tirdtrack.data.pairs import PairDataset

from .hooks import (
    BestCheckpoint,
    EarlyStop,
    Hook,
    MetricsLog,
    PairValidation,
    PeriodicCheckpoint,
    TensorBoard,
    TrackerValidation,
)
from .objective import Objective
from .optim import build_optimizer, freeze_for_stage
from .runtime import (
    CHECKPOINT_DIR,
    FINAL_NAME,
    DistInfo,
    amp_dtype,
    resolve_device,
    sum_across_ranks,
    to_channels_last,
    to_device,
)
from .schedule import build_scheduler

__all__ = [
    "DistInfo",
    "TrainResult",
    "Trainer",
    "latest_checkpoint",
    "make_run_dir",
    "resolve_device",
    "write_resolved_config",
]

log = logging.getLogger(__name__)


@dataclass
class TrainResult:
    """What a finished (or stopped) run leaves behind (``model``: the trained, unwrapped net;
    ``stopped_early``: an ``EarlyStop`` hook ended it before ``train.epochs``)."""

    run_dir: Path
    final_checkpoint: Path | None
    epochs_done: int
    history: list[dict[str, float]] = field(default_factory=list)
    model: nn.Module | None = None
    stopped_early: bool = False


def make_run_dir(root: str | Path, name: str) -> Path:
    """Create ``root/<name>-NNN`` with the next free number (001, 002, …) and return it."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    prefix = f"{name}-"
    taken = [
        int(p.name[len(prefix) :])
        for p in root.iterdir()
        if p.name.startswith(prefix) and p.name[len(prefix) :].isdigit()
    ]
    k = max(taken, default=0) + 1
    while True:
        path = root / f"{prefix}{k:03d}"
        try:
            path.mkdir()
            return path
        except FileExistsError:
            k += 1  # another process took this number in the meantime


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The highest-epoch ``checkpoints/epoch_NNNN.pt`` of a run, or ``None``."""
    files = sorted((Path(run_dir) / CHECKPOINT_DIR).glob("epoch_*.pt"))
    return files[-1] if files else None


def _epoch_seed(seed: int, epoch: int, rank: int) -> int:
    # distinct, reproducible streams per (epoch, rank); kept below 2**63 for manual_seed
    return (seed * 1_000_003 + epoch * 10_007 + rank) % (2**63 - 1)


def _set_train_mode(model: nn.Module) -> None:
    """``train()``, but normalisation layers whose parameters are all frozen stay in eval mode.

    Otherwise a frozen BatchNorm (a frozen backbone, or the box head during the score stage) would
    still drift its running statistics towards the training batches.
    """
    model.train()
    for module in model.modules():
        if isinstance(module, nn.modules.batchnorm._BatchNorm):
            params = list(module.parameters(recurse=False))
            if params and not any(p.requires_grad for p in params):
                module.eval()


class Trainer:
    """Trains one stage of one experiment.

    Args:
        cfg: the resolved experiment config.
        model: the built (and, as configured, weight-transferred) ``TrackerNet``.
        train_set: the training :class:`PairDataset`.
        val_set: validation pairs (fixed epoch 0) or ``None``.
        run_dir: where checkpoints and logs go (shared by all processes).
        device: this process's device.
        dist_info: rank and world size; ``torch.distributed`` must be initialised when > 1.
        val_sequences: whole validation sequences for the tracker-level AO (``train.val_ao``).
        hooks: what runs around the epochs (``tirdtrack.train.hooks``); ``None`` =
            :meth:`default_hooks`, built from ``cfg.train``.
    """

    def __init__(
        self,
        cfg: ExperimentConfig,
        model: nn.Module,
        train_set: PairDataset,
        val_set: PairDataset | None,
        run_dir: Path,
        device: torch.device,
        dist_info: DistInfo | None = None,
        val_sequences: list[Sequence] | None = None,
        hooks: list[Hook] | None = None,
    ) -> None:
        self.cfg = cfg
        self.val_sequences = list(val_sequences or [])
        self.tcfg = cfg.train
        self.dist = dist_info or DistInfo()
        self.device = device
        self.run_dir = Path(run_dir)
        self.train_set = train_set
        self.val_set = val_set
        frozen = freeze_for_stage(
            model,
            self.tcfg.stage,
            self.tcfg.score_param_keys,
            self.tcfg.backbone_param_keys,
            self.tcfg.backbone_lr_mult,
        )
        if frozen:
            log.info("stage %r: %d parameter tensors frozen", self.tcfg.stage, len(frozen))
        self.model = model.to(device)
        if self.tcfg.channels_last:
            # 4-D weights (the convolutions) in NHWC; every image batch follows in ``step``
            self.model.to(memory_format=torch.channels_last)
        self.optimizer = build_optimizer(
            self.model,
            self.tcfg.lr,
            self.tcfg.backbone_lr_mult,
            self.tcfg.weight_decay,
            self.tcfg.betas,
            self.tcfg.backbone_param_keys,
            self.tcfg.optimizer_impl,
        )
        per_step = self.tcfg.batch_size * self.dist.world_size
        self.iters_per_epoch = self.tcfg.samples_per_epoch // per_step
        if self.iters_per_epoch < 1:
            raise ValueError(
                f"train.samples_per_epoch ({self.tcfg.samples_per_epoch}) is less than one "
                f"global batch ({self.tcfg.batch_size} × {self.dist.world_size} processes)"
            )
        self.scheduler = build_scheduler(
            self.optimizer,
            self.tcfg.epochs,
            self.iters_per_epoch,
            self.tcfg.warmup_epochs,
            self.tcfg.min_lr_ratio,
        )
        self.amp = amp_dtype(self.tcfg.amp, device)
        use_scaler = self.amp == torch.float16 and device.type == "cuda"
        self.scaler = torch.amp.GradScaler("cuda") if use_scaler else None
        self.objective = Objective.for_stage(
            self.model,
            self.tcfg.stage,
            self.tcfg.l1_weight,
            self.tcfg.giou_weight,
            self.tcfg.score_weight,
        )
        if self.dist.distributed:
            ids = [device.index] if device.type == "cuda" else None
            self.net: nn.Module = nn.parallel.DistributedDataParallel(self.model, device_ids=ids)
        else:
            self.net = self.model
        if self.tcfg.compile:
            # the training forward only; validation and checkpoints use the plain module
            self.net = torch.compile(self.net)  # type: ignore[assignment]
        self.trainable = [p for p in self.model.parameters() if p.requires_grad]
        self.epoch = 0
        self.iteration = 0
        self.history: list[dict[str, float]] = []
        self.stop_epoch = self.tcfg.epochs
        self.stop_requested = False
        self.hooks: list[Hook] = []
        self.register(*(self.default_hooks() if hooks is None else hooks))

    # -- hooks -----------------------------------------------------------------------------------
    def default_hooks(self) -> list[Hook]:
        """The hooks ``cfg.train`` asks for, in the order they must run after an epoch:
        validations (pairs, tracker) add scores → ``best.pt`` → logs → early stop → checkpoint."""
        t = self.tcfg
        hooks: list[Hook] = []
        if self.val_set is not None:
            hooks.append(PairValidation(self.val_set, t.val_every))
        if t.val_ao and self.val_sequences:
            hooks.append(TrackerValidation(self.val_sequences, t.val_ao_sequences, t.val_every))
        if t.keep_best:
            hooks.append(BestCheckpoint())
        if t.tensorboard:
            hooks.append(TensorBoard(t.log_every))
        hooks.append(MetricsLog())
        if t.early_stop_patience > 0:
            hooks.append(EarlyStop(t.early_stop_patience, t.early_stop_min_delta))
        hooks.append(PeriodicCheckpoint(t.checkpoint_every, t.keep_last))
        return hooks

    def register(self, *hooks: Hook) -> None:
        """Append ``hooks`` (called after those already registered) and give them this trainer."""
        for hook in hooks:
            hook.trainer = self
            self.hooks.append(hook)

    def _call(self, event: str, *args: Any) -> None:
        for hook in self.hooks:
            getattr(hook, event)(*args)

    # -- state -----------------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything besides the weights that an exact resume needs (``weights_only``-safe)."""
        return {
            "epoch": self.epoch,
            "iteration": self.iteration,
            "world_size": self.dist.world_size,
            "optimizer": self.optimizer.state_dict(),
            "scheduler": self.scheduler.state_dict(),
            "scaler": self.scaler.state_dict() if self.scaler is not None else None,
            "history": self.history,
        }

    def save(self, path: Path) -> Path:
        """Write a checkpoint (rank 0 only; other ranks return at once)."""
        from tirdtrack.models import save_checkpoint

        if self.dist.is_main:
            save_checkpoint(path, self.model, self.cfg, extra=self.state())
        return path

    def resume(self, path: str | Path) -> None:
        """Restore weights and training state from one of this trainer's checkpoints.

        (``MetricsLog`` rewrites ``metrics.jsonl`` to the restored history when ``fit`` starts.)
        """
        from tirdtrack.models.checkpoint import read_checkpoint

        ckpt = read_checkpoint(path)
        extra = ckpt.get("extra") or {}
        for key in ("epoch", "iteration", "optimizer", "scheduler"):
            if key not in extra:
                raise ValueError(f"{path}: not a training checkpoint (no {key!r}); use --init")
        if extra.get("world_size", 1) != self.dist.world_size:
            # the data order is the same either way; per-rank dropout streams are not
            log.warning(
                "%s: written by %d processes, resuming with %d: not bit-exact",
                path,
                extra["world_size"],
                self.dist.world_size,
            )
        self.model.load_state_dict(ckpt["model_state"], strict=True)
        self.optimizer.load_state_dict(extra["optimizer"])
        self.scheduler.load_state_dict(extra["scheduler"])
        if self.scaler is not None and extra.get("scaler"):
            self.scaler.load_state_dict(extra["scaler"])
        self.epoch = int(extra["epoch"])
        self.iteration = int(extra["iteration"])
        self.history = list(extra.get("history") or [])
        log.info("resumed from %s at epoch %d, iteration %d", path, self.epoch, self.iteration)

    # -- what the hooks use ----------------------------------------------------------------------
    def autocast(self) -> contextlib.AbstractContextManager[Any]:
        """``train.amp``'s autocast on this device (a no-op in full precision)."""
        if self.amp is None:
            return contextlib.nullcontext()
        return torch.autocast(device_type=self.device.type, dtype=self.amp)

    def forward(
        self, batch: dict[str, Any], net: nn.Module | None = None
    ) -> dict[str, torch.Tensor]:
        """The network's output dict on a (device) batch; ``net`` defaults to the DDP wrapper."""
        net = self.net if net is None else net
        if "search_present" in batch:  # a model with optional modalities (modality dropout)
            return net(
                batch["template"],
                batch["search"],
                batch["template_mask"],
                batch["search_mask"],
                batch["template_present"],
                batch["search_present"],
            )
        return net(batch["template"], batch["search"], batch["template_mask"], batch["search_mask"])

    def loader(self, dataset: PairDataset, drop_last: bool) -> Iterable[Any]:
        """This process's share of ``dataset`` in batches of ``train.batch_size``."""
        return build_loader(  # type: ignore[no-any-return]
            dataset,
            self.tcfg.batch_size,
            self.cfg.data.num_workers,
            self.dist.rank,
            self.dist.world_size,
            drop_last=drop_last,
            pin_memory=self.device.type == "cuda",
        )

    def progress(self, loader: Iterable[Any], desc: str) -> Iterable[Any]:
        """``loader`` behind a tqdm bar on rank 0 when ``train.progress`` (else as is)."""
        if not (self.dist.is_main and self.tcfg.progress):
            return loader
        from tqdm import tqdm

        return tqdm(loader, desc=desc, leave=False, dynamic_ncols=True, file=sys.stderr)

    def lrs(self) -> dict[str, float]:
        """Current learning rate of every parameter group, keyed ``lr/<group name>``."""
        return {f"lr/{g['name']}": float(g["lr"]) for g in self.optimizer.param_groups}

    # -- one step / one epoch --------------------------------------------------------------------
    def step(self, batch: dict[str, Any]) -> dict[str, float]:
        """One optimisation step on one batch; returns the loss parts as floats."""
        batch = to_device(batch, self.device)
        if self.tcfg.channels_last:
            batch = to_channels_last(batch)
        with self.autocast():
            outputs = self.forward(batch)
        loss, parts = self.objective(outputs, batch)
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"non-finite loss {loss.item()} at epoch {self.epoch + 1}, iteration "
                f"{self.iteration}; lower train.lr or check the data"
            )
        self.optimizer.zero_grad(set_to_none=True)
        if self.scaler is not None:
            self.scaler.scale(loss).backward()
            self.scaler.unscale_(self.optimizer)
        else:
            loss.backward()
        if self.tcfg.grad_clip > 0:
            # the multi-tensor norm gives the loop's result bit for bit (tests/train/test_speed.py)
            foreach = self.tcfg.optimizer_impl != "loop"
            nn.utils.clip_grad_norm_(self.trainable, self.tcfg.grad_clip, foreach=foreach)
        if self.scaler is not None:
            self.scaler.step(self.optimizer)
            self.scaler.update()
        else:
            self.optimizer.step()
        self.scheduler.step()
        self.iteration += 1
        return {k: float(v) for k, v in parts.items()}

    def train_epoch(self) -> dict[str, float]:
        """Run epoch ``self.epoch + 1``; returns the mean loss parts (over all processes)."""
        self.train_set.set_epoch(self.epoch)
        torch.manual_seed(_epoch_seed(self.tcfg.seed, self.epoch, self.dist.rank))
        _set_train_mode(self.model)
        loader = self.loader(self.train_set, drop_last=True)
        bar = self.progress(loader, f"epoch {self.epoch + 1}/{self.tcfg.epochs}")
        sums: dict[str, float] = {}
        n = 0
        start = time.perf_counter()
        for batch in bar:
            parts = self.step(batch)
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
            n += 1
            self._call("after_step", parts)
            if hasattr(bar, "set_postfix"):
                bar.set_postfix(loss=f"{parts['total']:.4f}")
        elapsed = time.perf_counter() - start
        keys = sorted(sums)
        *totals, count = sum_across_ranks([*(sums[k] for k in keys), n], self.dist, self.device)
        out = {f"train/{k}": v / max(count, 1.0) for k, v in zip(keys, totals, strict=True)}
        out["train/samples_per_s"] = n * self.tcfg.batch_size * self.dist.world_size / elapsed
        return out

    # -- the loop --------------------------------------------------------------------------------
    def fit(self, until_epoch: int | None = None) -> TrainResult:
        """Train from ``self.epoch`` to ``train.epochs``, or stop after ``until_epoch`` (the
        schedule still spans ``train.epochs``), or when a hook sets ``stop_requested``."""
        self.stop_epoch = (
            self.tcfg.epochs if until_epoch is None else min(until_epoch, self.tcfg.epochs)
        )
        self.stop_requested = False
        final: Path | None = None
        try:
            self._call("before_train")
            while self.epoch < self.stop_epoch and not self.stop_requested:
                self._call("before_epoch")
                row = self.train_epoch()
                self.epoch += 1
                row["epoch"] = float(self.epoch)
                row.update(self.lrs())
                self.history.append(row)  # the hooks fill it in (validation) and read it
                try:
                    self._call("after_epoch", row)
                except BaseException:
                    # a failing (or interrupted) validation must not cost the epoch just
                    # trained: the checkpoint hook keeps it, so --resume goes on from here
                    self._call("on_epoch_error")
                    raise
                self._barrier()
            if self.epoch == self.tcfg.epochs or self.stop_requested:
                final = self.save(self.run_dir / FINAL_NAME)
                self._barrier()  # every rank returns only once the file exists
        finally:
            self._call("after_train")
        return TrainResult(
            self.run_dir, final, self.epoch, self.history, self.model, self.stop_requested
        )

    def _barrier(self) -> None:
        if self.dist.distributed:
            dist.barrier()


def write_resolved_config(run_dir: Path, cfg: ExperimentConfig) -> Path:
    """``run_dir/config.yaml``, written atomically."""
    path = run_dir / "config.yaml"
    tmp = path.with_name(f".config.yaml.tmp-{os.getpid()}")
    tmp.write_text(dump_config(cfg), encoding="utf-8")
    os.replace(tmp, path)
    return path

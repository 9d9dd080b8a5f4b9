"""The trainer: epochs of pair batches, AMP, DDP, checkpoints, exact resume, validation, logs.

One code path runs on a CPU, one GPU, or many processes under ``torchrun`` (DDP; NCCL on GPUs,
gloo on CPUs). Exactness of resume rests on three facts: every sample is a pure function of
``(seed, epoch, index)`` (``tirdtrack.data``); the torch RNG (dropout) is re-seeded at the start
of every epoch from ``(seed, epoch, rank)``; checkpoints are written at epoch ends and hold the
model, optimiser, scheduler and AMP scaler states with the epoch and iteration counters. A run
killed after epoch ``e`` and resumed therefore ends with the same weights as one never stopped.

Run directory (``make_run_dir``; auto-numbered ``<root>/<name>-NNN``)::

    config.yaml       the resolved experiment config
    train.log         the log of rank 0
    metrics.jsonl     one JSON line per epoch (loss parts, lr per group, validation)
    tb/               TensorBoard scalars
    checkpoints/      epoch_NNNN.pt, the last ``keep_last`` kept
    final.pt          the weights after the last epoch
    best.pt           the checkpoint of the best validation so far (``keep_best``; ``val/ao``
                      where the tracker ran, else ``val/iou``): selection on val, never on test
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from tirdtrack.config.loader import dump_config
from tirdtrack.config.schema import ExperimentConfig
from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.boxes import torch_box_iou
from tirdtrack.core.sequence import Sequence
from tirdtrack.data.loader import build_loader
from tirdtrack.data.pairs import PairDataset

from .objective import Objective, gt_xyxy_clamped
from .optim import build_optimizer, freeze_for_stage
from .schedule import build_scheduler

__all__ = [
    "DistInfo",
    "TrainResult",
    "Trainer",
    "latest_checkpoint",
    "make_run_dir",
    "write_resolved_config",
]

log = logging.getLogger(__name__)

CHECKPOINT_DIR = "checkpoints"
BEST_NAME = "best.pt"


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


@dataclass
class TrainResult:
    """What a finished (or stopped) run leaves behind (``model``: the trained, unwrapped net)."""

    run_dir: Path
    final_checkpoint: Path | None
    epochs_done: int
    history: list[dict[str, float]] = field(default_factory=list)
    model: nn.Module | None = None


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


def _epoch_seed(seed: int, epoch: int, rank: int) -> int:
    # distinct, reproducible streams per (epoch, rank); kept below 2**63 for manual_seed
    return (seed * 1_000_003 + epoch * 10_007 + rank) % (2**63 - 1)


def _to_device(batch: Any, device: torch.device) -> Any:
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, dict):
        return {k: _to_device(v, device) for k, v in batch.items()}
    return batch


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
        self.optimizer = build_optimizer(
            self.model,
            self.tcfg.lr,
            self.tcfg.backbone_lr_mult,
            self.tcfg.weight_decay,
            self.tcfg.betas,
            self.tcfg.backbone_param_keys,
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
        self.trainable = [p for p in self.model.parameters() if p.requires_grad]
        self.epoch = 0
        self.iteration = 0
        self.history: list[dict[str, float]] = []
        self._writer: Any = None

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
        """Restore weights and training state from one of this trainer's checkpoints."""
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
        if self.dist.is_main:
            # Rows the interrupted run logged after this checkpoint would be logged again:
            # metrics.jsonl is rewritten to the checkpoint's history, one row per epoch.
            text = "".join(json.dumps(row, sort_keys=True) + "\n" for row in self.history)
            atomic_write_text(self.run_dir / "metrics.jsonl", text)
        log.info("resumed from %s at epoch %d, iteration %d", path, self.epoch, self.iteration)

    # -- one step / one epoch --------------------------------------------------------------------
    def _autocast(self) -> contextlib.AbstractContextManager[Any]:
        if self.amp is None:
            return contextlib.nullcontext()
        return torch.autocast(device_type=self.device.type, dtype=self.amp)

    def _forward(
        self, batch: dict[str, Any], net: nn.Module | None = None
    ) -> dict[str, torch.Tensor]:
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

    def step(self, batch: dict[str, Any]) -> dict[str, float]:
        """One optimisation step on one batch; returns the loss parts as floats."""
        batch = _to_device(batch, self.device)
        with self._autocast():
            outputs = self._forward(batch)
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
            nn.utils.clip_grad_norm_(self.trainable, self.tcfg.grad_clip)
        if self.scaler is not None:
            self.scaler.step(self.optimizer)
            self.scaler.update()
        else:
            self.optimizer.step()
        self.scheduler.step()
        self.iteration += 1
        return {k: float(v) for k, v in parts.items()}

    def _loader(self, dataset: PairDataset, drop_last: bool) -> Any:
        return build_loader(
            dataset,
            self.tcfg.batch_size,
            self.cfg.data.num_workers,
            self.dist.rank,
            self.dist.world_size,
            drop_last=drop_last,
            pin_memory=self.device.type == "cuda",
        )

    def _mean_across_ranks(self, sums: dict[str, float], count: float) -> dict[str, float]:
        keys = sorted(sums)
        t = torch.tensor([*(sums[k] for k in keys), count], dtype=torch.float64)
        if self.dist.distributed:
            t = t.to(self.device)
            dist.all_reduce(t)
            t = t.cpu()
        total = max(float(t[-1]), 1.0)
        return {k: float(v) / total for k, v in zip(keys, t[:-1].tolist(), strict=True)}

    def train_epoch(self) -> dict[str, float]:
        """Run epoch ``self.epoch + 1``; returns the mean loss parts (over all processes)."""
        epoch = self.epoch
        self.train_set.set_epoch(epoch)
        torch.manual_seed(_epoch_seed(self.tcfg.seed, epoch, self.dist.rank))
        _set_train_mode(self.model)
        loader = self._loader(self.train_set, drop_last=True)
        sums: dict[str, float] = {}
        n = 0
        bar = self._progress(loader, f"epoch {epoch + 1}/{self.tcfg.epochs}")
        start = time.perf_counter()
        for batch in bar:
            parts = self.step(batch)
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
            n += 1
            if self.dist.is_main and self.iteration % max(self.tcfg.log_every, 1) == 0:
                self._scalars({f"loss/{k}": v for k, v in parts.items()}, self.iteration)
                self._scalars(self.lrs(), self.iteration)
            if hasattr(bar, "set_postfix"):
                bar.set_postfix(loss=f"{parts['total']:.4f}")
        elapsed = time.perf_counter() - start
        means = self._mean_across_ranks(sums, n)
        out = {f"train/{k}": v for k, v in means.items()}
        out["train/samples_per_s"] = n * self.tcfg.batch_size * self.dist.world_size / elapsed
        return out

    def lrs(self) -> dict[str, float]:
        """Current learning rate of every parameter group, keyed ``lr/<group name>``."""
        return {f"lr/{g['name']}": float(g["lr"]) for g in self.optimizer.param_groups}

    @torch.no_grad()
    def validate(self) -> dict[str, float]:
        """Mean IoU of predicted search-crop boxes on the validation pairs (and score accuracy).

        Until the tracking issue lands this is the validation score: the IoU, in the search crop,
        between the predicted and the true box over positive samples.
        """
        if self.val_set is None:
            return {}
        self.model.eval()
        self.val_set.set_epoch(0)
        loader = self._loader(self.val_set, drop_last=False)
        iou_sum, n_pos, acc_sum, n_all = 0.0, 0.0, 0.0, 0.0
        for batch in self._progress(loader, "validate"):
            batch = _to_device(batch, self.device)
            with self._autocast():
                # the unwrapped model: DDP's forward would sync buffers across ranks, and the
                # validation shards may differ by one batch
                out = self._forward(batch, self.model)
            pos = batch["label"] > 0.5
            if pos.any():
                gt = gt_xyxy_clamped(batch["search_box"].float())
                iou = torch_box_iou(out["boxes_xyxy"].float()[pos], gt[pos])
                iou_sum += float(iou.sum())
                n_pos += float(pos.sum())
            if "score_logits" in out:
                pred = out["score_logits"].reshape(-1) > 0
                acc_sum += float((pred == pos).float().sum())
                n_all += float(pos.numel())
        t = torch.tensor([iou_sum, n_pos, acc_sum, n_all], dtype=torch.float64)
        if self.dist.distributed:
            t = t.to(self.device)
            dist.all_reduce(t)
            t = t.cpu()
        iou_sum, n_pos, acc_sum, n_all = t.tolist()
        res = {"val/iou": iou_sum / n_pos if n_pos else math.nan}
        if n_all:
            res["val/score_acc"] = acc_sum / n_all
        return res

    @torch.no_grad()
    def validate_ao(self) -> dict[str, float]:
        """GOT-10k AO and SR@0.5 of the real tracker on the validation sequences.

        Each process tracks its share of the sequences (``rank::world``); the IoUs are pooled
        over all frames of all sequences, as GOT-10k does.
        """
        from tirdtrack.eval.metrics import SequenceRun, ao_ious
        from tirdtrack.track.net_tracker import NetTracker
        from tirdtrack.track.runner import track_sequence

        seqs = self.val_sequences
        if self.tcfg.val_ao_sequences > 0:
            seqs = seqs[: self.tcfg.val_ao_sequences]
        if not seqs:
            return {}
        # the experiment's track section, resolved as every other entry point does
        tracker = NetTracker(self.model, self.cfg.model.encoding, self.device, self.cfg.track)
        total, count, hits = 0.0, 0.0, 0.0
        for seq in seqs[self.dist.rank :: self.dist.world_size]:
            res = track_sequence(tracker, seq)
            run = SequenceRun.of(seq, res)
            ious = ao_ious(run)
            total += float(ious.sum())
            count += float(len(ious))
            hits += float((ious > 0.5).sum())
        t = torch.tensor([total, count, hits], dtype=torch.float64)
        if self.dist.distributed:
            t = t.to(self.device)
            dist.all_reduce(t)
            t = t.cpu()
        total, count, hits = t.tolist()
        if not count:
            return {}
        return {"val/ao": total / count, "val/sr50": hits / count}

    # -- the loop --------------------------------------------------------------------------------
    def fit(self, until_epoch: int | None = None) -> TrainResult:
        """Train from ``self.epoch`` to ``train.epochs`` (or stop after ``until_epoch``)."""
        stop = self.tcfg.epochs if until_epoch is None else min(until_epoch, self.tcfg.epochs)
        ckpt_dir = self.run_dir / CHECKPOINT_DIR
        final: Path | None = None
        try:
            while self.epoch < stop:
                row = self.train_epoch()
                self.epoch += 1
                row["epoch"] = float(self.epoch)
                row.update(self.lrs())
                every = self.tcfg.val_every
                if self.val_set is not None and (
                    (every > 0 and self.epoch % every == 0) or self.epoch == self.tcfg.epochs
                ):
                    try:
                        row.update(self.validate())
                        if self.tcfg.val_ao:
                            row.update(self.validate_ao())
                    except BaseException:
                        # a failing (or interrupted) validation must not cost the epoch just
                        # trained: keep it, so --resume goes on from here (without its scores)
                        self.save(ckpt_dir / f"epoch_{self.epoch:04d}.pt")
                        raise
                best = self._is_best(row)
                self.history.append(row)
                if best:
                    self.save(self.run_dir / BEST_NAME)
                self._log_epoch(row)
                every = self.tcfg.checkpoint_every
                if (every > 0 and self.epoch % every == 0) or self.epoch == stop:
                    self.save(ckpt_dir / f"epoch_{self.epoch:04d}.pt")
                    self._prune(ckpt_dir)
                if self.dist.distributed:
                    dist.barrier()
            if self.epoch == self.tcfg.epochs:
                final = self.save(self.run_dir / "final.pt")
                if self.dist.distributed:
                    dist.barrier()  # every rank returns only once the file exists
        finally:
            if self._writer is not None:
                self._writer.close()
                self._writer = None
        return TrainResult(self.run_dir, final, self.epoch, self.history, self.model)

    # -- logging ---------------------------------------------------------------------------------
    def _progress(self, loader: Any, desc: str) -> Iterator[Any] | Any:
        if not (self.dist.is_main and self.tcfg.progress):
            return loader
        from tqdm import tqdm

        return tqdm(loader, desc=desc, leave=False, dynamic_ncols=True, file=sys.stderr)

    def _scalars(self, values: dict[str, float], step: int) -> None:
        if not self.dist.is_main or not self.tcfg.tensorboard:
            return
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.run_dir / "tb"))
        for k, v in values.items():
            if math.isfinite(v):
                self._writer.add_scalar(k, v, step)

    def _log_epoch(self, row: dict[str, float]) -> None:
        if not self.dist.is_main:
            return
        self._scalars({k: v for k, v in row.items() if k != "epoch"}, self.epoch)
        with open(self.run_dir / "metrics.jsonl", "a", encoding="utf-8") as f:
            f.write(json.dumps(row, sort_keys=True) + "\n")
        shown = ", ".join(f"{k} {v:.4g}" for k, v in sorted(row.items()) if k != "epoch")
        log.info("epoch %d/%d: %s", self.epoch, self.tcfg.epochs, shown)

    def _is_best(self, row: dict[str, float]) -> bool:
        """Whether ``row`` (not yet in the history) beats every earlier validation."""
        if not self.tcfg.keep_best:
            return False
        key = next((k for k in ("val/ao", "val/iou") if k in row), None)
        if key is None or not math.isfinite(row[key]):
            return False
        earlier = [r[key] for r in self.history if key in r and math.isfinite(r[key])]
        if earlier and row[key] <= max(earlier):
            return False
        log.info("epoch %d: best %s so far (%.4f) → %s", self.epoch, key, row[key], BEST_NAME)
        return True

    def _prune(self, ckpt_dir: Path) -> None:
        if not self.dist.is_main:
            return
        files = sorted(ckpt_dir.glob("epoch_*.pt"))
        for old in files[: max(len(files) - self.tcfg.keep_last, 0)]:
            old.unlink(missing_ok=True)


def write_resolved_config(run_dir: Path, cfg: ExperimentConfig) -> Path:
    """``run_dir/config.yaml``, written atomically."""
    path = run_dir / "config.yaml"
    tmp = path.with_name(f".config.yaml.tmp-{os.getpid()}")
    tmp.write_text(dump_config(cfg), encoding="utf-8")
    os.replace(tmp, path)
    return path

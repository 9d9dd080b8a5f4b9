"""Trainer hooks: every concern around the epochs as one small class (detectron2's hook idea).

``Trainer.fit`` trains epochs and calls its hooks, in list order, at fixed points:

- ``before_train()`` once when ``fit`` starts (also after a resume);
- ``before_epoch()`` before each epoch's first step;
- ``after_step(parts)`` after every optimisation step, with the step's loss parts;
- ``after_epoch(row)`` after each epoch, with that epoch's metrics row, which is already the last
  entry of ``trainer.history``: validation hooks add their scores to it, later hooks read them;
- ``on_epoch_error()`` when an ``after_epoch`` hook raised (the epoch is trained, its row may
  lack scores), before the error propagates;
- ``after_train()`` when ``fit`` ends, normally or by an error.

A hook reads and sets the trainer through ``self.trainer`` (set by ``Trainer.register``; what it
may use is :class:`TrainerState`). Hooks that write files write on rank 0 only; validations run
on every rank and sum their counts across ranks, so every rank sees the same scores and takes the
same decisions. The default list (``Trainer.default_hooks``) is, in order: :class:`PairValidation`,
:class:`TrackerValidation`, :class:`BestCheckpoint`, :class:`TensorBoard`, :class:`MetricsLog`,
:class:`EarlyStop`, :class:`PeriodicCheckpoint`.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Protocol

import torch
from torch import nn

from tirdtrack.config.schema import ExperimentConfig
from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.boxes import torch_box_iou
from tirdtrack.core.sequence import Sequence
from tirdtrack.data.pairs import PairDataset
from tirdtrack.models.losses import gt_xyxy_clamped

from .runtime import (
    BEST_NAME,
    CHECKPOINT_DIR,
    METRICS_NAME,
    DistInfo,
    checkpoint_path,
    sum_across_ranks,
    to_device,
)

__all__ = [
    "SELECTION_KEYS",
    "BestCheckpoint",
    "EarlyStop",
    "Hook",
    "MetricsLog",
    "PairValidation",
    "PeriodicCheckpoint",
    "TensorBoard",
    "TrackerValidation",
    "TrainerState",
    "selection_key",
    "validation_due",
]

log = logging.getLogger(__name__)

#: the validation score that selects ``best.pt`` and drives early stopping, first present wins:
#: the tracker's AO where it ran, else the crop-level IoU (selection on val, never on test)
SELECTION_KEYS = ("val/ao", "val/iou")


class TrainerState(Protocol):
    """What a hook may read and set on the trainer (``tirdtrack.train.Trainer`` has it all)."""

    cfg: ExperimentConfig
    model: nn.Module
    device: torch.device
    dist: DistInfo
    run_dir: Path
    epoch: int  # epochs done (during after_epoch: including the one just trained)
    iteration: int  # optimisation steps done
    history: list[dict[str, float]]  # one metrics row per epoch done
    stop_epoch: int  # the epoch this fit() ends after
    stop_requested: bool  # set by a hook: end fit() after this epoch (and write final.pt)

    def save(self, path: Path) -> Path: ...
    def lrs(self) -> dict[str, float]: ...
    def loader(self, dataset: PairDataset, drop_last: bool) -> Iterable[Any]: ...
    def forward(
        self, batch: dict[str, Any], net: nn.Module | None = None
    ) -> dict[str, torch.Tensor]: ...
    def autocast(self) -> contextlib.AbstractContextManager[Any]: ...
    def progress(self, loader: Iterable[Any], desc: str) -> Iterable[Any]: ...


class Hook:
    """Base class: every event is a no-op; a hook overrides the ones it needs."""

    trainer: TrainerState

    def before_train(self) -> None:
        """``fit`` starts (``trainer.epoch`` is the epoch it resumes after, 0 for a new run)."""

    def before_epoch(self) -> None:
        """Epoch ``trainer.epoch + 1`` is about to start."""

    def after_step(self, parts: dict[str, float]) -> None:
        """Step ``trainer.iteration`` is done; ``parts`` are its loss parts (``total``, …)."""

    def after_epoch(self, row: dict[str, float]) -> None:
        """Epoch ``trainer.epoch`` is done; ``row`` (= ``trainer.history[-1]``) holds its
        ``train/*`` means, ``epoch``, ``lr/*`` and what earlier hooks added."""

    def on_epoch_error(self) -> None:
        """An ``after_epoch`` hook of epoch ``trainer.epoch`` raised; the error follows."""

    def after_train(self) -> None:
        """``fit`` ends (after the last epoch, an early stop, or an error)."""


def validation_due(epoch: int, every: int, last_epoch: int) -> bool:
    """Whether epoch ``epoch`` (1-based) validates: every ``every`` epochs (0 = never) and
    always at the schedule's last epoch."""
    return (every > 0 and epoch % every == 0) or epoch == last_epoch


def selection_key(row: dict[str, float]) -> str | None:
    """The first of :data:`SELECTION_KEYS` in ``row`` (``None``: the epoch did not validate)."""
    return next((k for k in SELECTION_KEYS if k in row), None)


# -- validation ------------------------------------------------------------------------------------


class PairValidation(Hook):
    """``val/iou``: mean IoU, in the search crop, between predicted and true boxes over the
    positive validation pairs (fixed epoch 0); ``val/score_acc``: share of pairs whose presence
    logit has the label's sign, where the network gives one (score head or heat-map peak).

    Runs every ``every`` epochs and at the schedule's last.
    """

    def __init__(self, dataset: PairDataset, every: int) -> None:
        self.dataset = dataset
        self.every = every

    def after_epoch(self, row: dict[str, float]) -> None:
        t = self.trainer
        if validation_due(t.epoch, self.every, t.cfg.train.epochs):
            row.update(self.evaluate())

    @torch.no_grad()
    def evaluate(self) -> dict[str, float]:
        """The scores over every rank's share of the pairs."""
        t = self.trainer
        t.model.eval()
        self.dataset.set_epoch(0)
        loader = t.loader(self.dataset, drop_last=False)
        iou_sum, n_pos, acc_sum, n_all = 0.0, 0.0, 0.0, 0.0
        for batch in t.progress(loader, "validate"):
            batch = to_device(batch, t.device)
            with t.autocast():
                # the unwrapped model: DDP's forward would sync buffers across ranks, and the
                # validation shards may differ by one batch
                out = t.forward(batch, t.model)
            pos = batch["label"] > 0.5
            if pos.any():
                gt = gt_xyxy_clamped(batch["search_box"].float())
                iou = torch_box_iou(out["boxes_xyxy"].float()[pos], gt[pos])
                iou_sum += float(iou.sum())
                n_pos += float(pos.sum())
            if "score_logits" in out:  # a presence logit exists (documented output key)
                pred = out["score_logits"].reshape(-1) > 0
                acc_sum += float((pred == pos).float().sum())
                n_all += float(pos.numel())
        iou_sum, n_pos, acc_sum, n_all = sum_across_ranks(
            [iou_sum, n_pos, acc_sum, n_all], t.dist, t.device
        )
        res = {"val/iou": iou_sum / n_pos if n_pos else math.nan}
        if n_all:
            res["val/score_acc"] = acc_sum / n_all
        return res


class TrackerValidation(Hook):
    """``val/ao``, ``val/sr50``: GOT-10k AO and SR@0.5 of the real tracker (``NetTracker`` with
    the experiment's ``track`` section) over the validation sequences.

    Each process tracks its share (``rank::world``); the IoUs are pooled over all frames of all
    sequences, as GOT-10k does. ``max_sequences`` > 0 keeps the first that many.
    """

    def __init__(self, sequences: list[Sequence], max_sequences: int, every: int) -> None:
        self.sequences = list(sequences[:max_sequences] if max_sequences > 0 else sequences)
        self.every = every

    def after_epoch(self, row: dict[str, float]) -> None:
        t = self.trainer
        if validation_due(t.epoch, self.every, t.cfg.train.epochs):
            row.update(self.evaluate())

    @torch.no_grad()
    def evaluate(self) -> dict[str, float]:
        """The scores (empty without sequences)."""
        from tirdtrack.eval.metrics import SequenceRun, ao_ious
        from tirdtrack.track.net_tracker import NetTracker
        from tirdtrack.track.runner import track_sequence

        if not self.sequences:
            return {}
        t = self.trainer
        # the experiment's track section, resolved as every other entry point does
        tracker = NetTracker(t.model, t.cfg.model.encoding, t.device, t.cfg.track)
        total, count, hits = 0.0, 0.0, 0.0
        for seq in self.sequences[t.dist.rank :: t.dist.world_size]:
            ious = ao_ious(SequenceRun.of(seq, track_sequence(tracker, seq)))
            total += float(ious.sum())
            count += float(len(ious))
            hits += float((ious > 0.5).sum())
        total, count, hits = sum_across_ranks([total, count, hits], t.dist, t.device)
        if not count:
            return {}
        return {"val/ao": total / count, "val/sr50": hits / count}


# -- checkpoints -----------------------------------------------------------------------------------


class BestCheckpoint(Hook):
    """``best.pt``: the checkpoint of the epoch whose selection score (:func:`selection_key`)
    beats every earlier validation (a tie keeps the earlier one; non-finite scores never win).

    ``keep_last`` pruning never touches it, so an early best epoch survives a long run.
    """

    def after_epoch(self, row: dict[str, float]) -> None:
        key = selection_key(row)
        if key is None or not math.isfinite(row[key]):
            return
        t = self.trainer
        earlier = [r[key] for r in t.history[:-1] if key in r and math.isfinite(r[key])]
        if earlier and row[key] <= max(earlier):
            return
        log.info("epoch %d: best %s so far (%.4f) → %s", t.epoch, key, row[key], BEST_NAME)
        t.save(t.run_dir / BEST_NAME)


class PeriodicCheckpoint(Hook):
    """``checkpoints/epoch_NNNN.pt`` every ``every`` epochs (0 = only the last) and at the end of
    each ``fit`` (the last epoch, ``until_epoch`` or an early stop); the newest ``keep_last``
    are kept. An epoch whose ``after_epoch`` hooks failed (a broken validation) is saved too, so
    ``--resume`` goes on from it."""

    def __init__(self, every: int, keep_last: int) -> None:
        if keep_last < 1:
            raise ValueError(f"keep_last must be >= 1, got {keep_last}")
        self.every = every
        self.keep_last = keep_last

    def after_epoch(self, row: dict[str, float]) -> None:
        t = self.trainer
        due = self.every > 0 and t.epoch % self.every == 0
        if due or t.epoch == t.stop_epoch or t.stop_requested:
            t.save(checkpoint_path(t.run_dir, t.epoch))
            self.prune()

    def on_epoch_error(self) -> None:
        t = self.trainer
        t.save(checkpoint_path(t.run_dir, t.epoch))

    def prune(self) -> None:
        """Delete all but the newest ``keep_last`` epoch checkpoints (rank 0)."""
        if not self.trainer.dist.is_main:
            return
        files = sorted((self.trainer.run_dir / CHECKPOINT_DIR).glob("epoch_*.pt"))
        for old in files[: max(len(files) - self.keep_last, 0)]:
            old.unlink(missing_ok=True)


# -- logging ---------------------------------------------------------------------------------------


class MetricsLog(Hook):
    """``metrics.jsonl``, one JSON row per epoch (sorted keys), and the INFO line of each epoch.

    On a resumed ``fit`` the file is first rewritten (atomically) to the checkpoint's history:
    rows the interrupted run logged after its last checkpoint would otherwise appear twice.
    """

    def before_train(self) -> None:
        t = self.trainer
        if t.epoch > 0 and t.dist.is_main:
            text = "".join(json.dumps(row, sort_keys=True) + "\n" for row in t.history)
            atomic_write_text(t.run_dir / METRICS_NAME, text)

    def after_epoch(self, row: dict[str, float]) -> None:
        t = self.trainer
        if not t.dist.is_main:
            return
        with open(t.run_dir / METRICS_NAME, "a", encoding="utf-8") as f:
            f.write(json.dumps(row, sort_keys=True) + "\n")
        shown = ", ".join(f"{k} {v:.4g}" for k, v in sorted(row.items()) if k != "epoch")
        log.info("epoch %d/%d: %s", t.epoch, t.cfg.train.epochs, shown)


class TensorBoard(Hook):
    """``tb/`` scalars (rank 0): the step's loss parts (``loss/*``) and learning rates every
    ``log_every`` steps, and every epoch row at its epoch. Non-finite values are skipped."""

    def __init__(self, log_every: int) -> None:
        self.log_every = max(log_every, 1)
        self._writer: Any = None

    def _scalars(self, values: dict[str, float], step: int) -> None:
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.trainer.run_dir / "tb"))
        for k, v in values.items():
            if math.isfinite(v):
                self._writer.add_scalar(k, v, step)

    def after_step(self, parts: dict[str, float]) -> None:
        t = self.trainer
        if t.dist.is_main and t.iteration % self.log_every == 0:
            self._scalars({f"loss/{k}": v for k, v in parts.items()}, t.iteration)
            self._scalars(t.lrs(), t.iteration)

    def after_epoch(self, row: dict[str, float]) -> None:
        t = self.trainer
        if t.dist.is_main:
            self._scalars({k: v for k, v in row.items() if k != "epoch"}, t.epoch)

    def after_train(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


# -- stopping --------------------------------------------------------------------------------------


class EarlyStop(Hook):
    """End training once ``patience`` validations in a row have not raised the selection score
    (:func:`selection_key`) by more than ``min_delta`` above the best so far.

    The count is recomputed from ``trainer.history`` at every validation, so it survives a
    resume. Stopping writes the epoch checkpoint and ``final.pt`` as a finished run does.
    """

    def __init__(self, patience: int, min_delta: float = 0.0) -> None:
        if patience < 1 or min_delta < 0:
            raise ValueError(
                f"early stop: patience must be >= 1 and min_delta >= 0, got "
                f"{patience} and {min_delta}"
            )
        self.patience = patience
        self.min_delta = min_delta

    def stale_validations(self, key: str) -> tuple[int, float]:
        """``(validations since the last improvement, best score)`` of ``key`` in the history."""
        best, stale = -math.inf, 0
        for r in self.trainer.history:
            v = r.get(key, math.nan)
            if not math.isfinite(v):
                continue
            if v > best + self.min_delta:
                best, stale = v, 0
            else:
                stale += 1
        return stale, best

    def after_epoch(self, row: dict[str, float]) -> None:
        key = selection_key(row)
        if key is None or not math.isfinite(row[key]):
            return
        stale, best = self.stale_validations(key)
        if stale >= self.patience:
            t = self.trainer
            log.info(
                "epoch %d: early stop, %s has not improved on %.4f (by more than %g) for %d "
                "validations",
                t.epoch,
                key,
                best,
                self.min_delta,
                stale,
            )
            t.stop_requested = True

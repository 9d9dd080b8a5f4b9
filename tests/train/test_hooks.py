"""Trainer hooks, each alone on a stand-in trainer (hand-computed schedules, files, scores), and
the loop's calling order and early stop on a real tiny training."""

from __future__ import annotations

import contextlib
import json
import logging
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import torch

from tirdtrack.config import load_config
from tirdtrack.train.hooks import (
    BestCheckpoint,
    EarlyStop,
    Hook,
    MetricsLog,
    PairValidation,
    PeriodicCheckpoint,
    TensorBoard,
    TrackerValidation,
    selection_key,
    validation_due,
)
from tirdtrack.train.runtime import DistInfo

from .conftest import synthetic_pairs

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "train"


class StandIn:
    """The part of a trainer the hooks touch; ``save`` writes the epoch into the file."""

    def __init__(self, run_dir: Path, epochs: int = 10) -> None:
        self.cfg = SimpleNamespace(train=SimpleNamespace(epochs=epochs))
        self.dist = DistInfo()
        self.device = torch.device("cpu")
        self.run_dir = run_dir
        self.epoch = 0
        self.iteration = 0
        self.history: list[dict[str, float]] = []
        self.stop_epoch = epochs
        self.stop_requested = False
        self.saved: list[tuple[str, int]] = []

    def save(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(str(self.epoch))
        self.saved.append((path.name, self.epoch))
        return path

    def lrs(self) -> dict[str, float]:
        return {"lr/rest": 0.5}

    def autocast(self) -> contextlib.AbstractContextManager[Any]:
        return contextlib.nullcontext()

    def progress(self, loader: Any, desc: str) -> Any:
        return loader


def _attach(hook: Hook, trainer: StandIn) -> Hook:
    hook.trainer = trainer  # type: ignore[assignment]
    return hook


def _epochs(trainer: StandIn, hooks: list[Hook], rows: list[dict[str, float]]) -> None:
    """Drive ``hooks`` through one ``after_epoch`` per row, as ``Trainer.fit`` does."""
    for row in rows:
        trainer.epoch += 1
        row = {"epoch": float(trainer.epoch), **row}
        trainer.history.append(row)
        for h in hooks:
            h.after_epoch(row)
        if trainer.stop_requested:
            break


def test_validation_schedule_and_selection_key() -> None:
    assert [e for e in range(1, 8) if validation_due(e, 3, 7)] == [3, 6, 7]
    assert [e for e in range(1, 5) if validation_due(e, 0, 4)] == [4]
    assert selection_key({"val/iou": 0.3, "val/ao": 0.2}) == "val/ao"
    assert selection_key({"val/iou": 0.3}) == "val/iou"
    assert selection_key({"train/total": 1.0}) is None


def test_periodic_checkpoint_keeps_exactly_keep_last(tmp_path: Path) -> None:
    t = StandIn(tmp_path, epochs=7)
    hook = _attach(PeriodicCheckpoint(every=2, keep_last=2), t)
    _epochs(t, [hook], [{}] * 7)
    # saved at 2, 4, 6 and the last epoch 7; the newest two remain
    assert t.saved == [(f"epoch_{e:04d}.pt", e) for e in (2, 4, 6, 7)]
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == [
        "epoch_0006.pt",
        "epoch_0007.pt",
    ]
    # every epoch, keep 3: exactly 3 files at every point from epoch 3 on
    t = StandIn(tmp_path / "b", epochs=5)
    hook = _attach(PeriodicCheckpoint(every=1, keep_last=3), t)
    counts = []
    for _ in range(5):
        _epochs(t, [hook], [{}])
        counts.append(len(list((t.run_dir / "checkpoints").glob("epoch_*.pt"))))
    assert counts == [1, 2, 3, 3, 3]
    assert [p.read_text() for p in sorted((t.run_dir / "checkpoints").iterdir())] == ["3", "4", "5"]
    with pytest.raises(ValueError, match="keep_last"):
        PeriodicCheckpoint(1, 0)


def test_periodic_checkpoint_at_until_epoch_early_stop_and_failure(tmp_path: Path) -> None:
    t = StandIn(tmp_path, epochs=10)
    t.stop_epoch = 3  # fit(until_epoch=3)
    hook = _attach(PeriodicCheckpoint(every=0, keep_last=5), t)
    _epochs(t, [hook], [{}] * 3)
    assert t.saved == [("epoch_0003.pt", 3)]
    t.epoch = 4
    t.stop_requested = True  # an early stop at epoch 5
    _epochs(t, [hook], [{}])
    assert t.saved[-1] == ("epoch_0005.pt", 5)
    t.stop_requested = False
    t.epoch = 6
    hook.on_epoch_error()
    assert t.saved[-1] == ("epoch_0006.pt", 6)


def test_best_checkpoint_tracks_the_maximum(tmp_path: Path) -> None:
    t = StandIn(tmp_path)
    hook = _attach(BestCheckpoint(), t)
    ao = [0.20, 0.50, 0.50, None, math.nan, 0.30, 0.60, 0.55]  # None: no validation that epoch
    _epochs(t, [hook], [{} if v is None else {"val/ao": v, "val/iou": 0.9} for v in ao])
    # a tie (epoch 3), a skipped validation (4) and NaN (5) never replace the best
    assert [e for name, e in t.saved] == [1, 2, 7]
    assert (tmp_path / "best.pt").read_text() == "7"
    # without the tracker, val/iou selects
    t = StandIn(tmp_path / "iou")
    hook = _attach(BestCheckpoint(), t)
    _epochs(t, [hook], [{"val/iou": v} for v in (0.4, 0.3, 0.45)])
    assert [e for _, e in t.saved] == [1, 3]


def test_early_stop_after_patience_stale_validations(tmp_path: Path) -> None:
    t = StandIn(tmp_path)
    hook = _attach(EarlyStop(patience=2), t)
    # best 0.3 → 0.5 (e2); 0.4 stale 1; 0.5 ties: stale 2 → stop after epoch 4
    _epochs(t, [hook], [{"val/ao": v} for v in (0.3, 0.5, 0.4, 0.5, 0.9)])
    assert t.stop_requested and t.epoch == 4
    assert hook.stale_validations("val/ao") == (2, 0.5)
    # epochs without a validation do not count; an improvement resets the count
    t = StandIn(tmp_path)
    hook = _attach(EarlyStop(patience=2), t)
    rows = [{"val/ao": 0.3}, {}, {"val/ao": 0.2}, {}, {"val/ao": 0.4}, {"val/ao": 0.1}, {}]
    _epochs(t, [hook], rows)
    assert not t.stop_requested and hook.stale_validations("val/ao") == (1, 0.4)


def test_early_stop_min_delta(tmp_path: Path) -> None:
    # min_delta 0.05: 0.34 is no improvement on 0.30 (stale 1), 0.36 is (best 0.36),
    # 0.40 is not (stale 1), 0.45 is; then 0.44, 0.46 → stale 2 → stop after epoch 7
    t = StandIn(tmp_path)
    hook = _attach(EarlyStop(patience=2, min_delta=0.05), t)
    _epochs(t, [hook], [{"val/iou": v} for v in (0.30, 0.34, 0.36, 0.40, 0.45, 0.44, 0.46)])
    assert t.stop_requested and t.epoch == 7
    assert hook.stale_validations("val/iou") == (2, 0.45)
    with pytest.raises(ValueError, match="patience"):
        EarlyStop(0)


def test_metrics_log_rows_line_and_resume_rewrite(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    t = StandIn(tmp_path, epochs=3)
    hook = _attach(MetricsLog(), t)
    hook.before_train()  # a fresh run writes nothing yet
    assert not (tmp_path / "metrics.jsonl").exists()
    with caplog.at_level(logging.INFO, logger="tirdtrack.train.hooks"):
        _epochs(t, [hook], [{"train/total": 1.5, "lr/rest": 0.25}, {"train/total": 1.25}])
    lines = (tmp_path / "metrics.jsonl").read_text().splitlines()
    assert lines[0] == '{"epoch": 1.0, "lr/rest": 0.25, "train/total": 1.5}'
    assert [json.loads(x)["epoch"] for x in lines] == [1.0, 2.0]
    assert "epoch 1/3: lr/rest 0.25, train/total 1.5" in caplog.messages
    # resumed after epoch 1: the file is rewritten to the checkpoint's history
    t.history = t.history[:1]
    t.epoch = 1
    hook.before_train()
    assert (tmp_path / "metrics.jsonl").read_text().splitlines() == lines[:1]


class _Writer:
    def __init__(self) -> None:
        self.scalars: list[tuple[str, float, int]] = []
        self.closed = False

    def add_scalar(self, tag: str, value: float, step: int) -> None:
        self.scalars.append((tag, value, step))

    def close(self) -> None:
        self.closed = True


def test_tensorboard_every_log_every_steps_and_epoch_rows(tmp_path: Path) -> None:
    t = StandIn(tmp_path)
    hook = _attach(TensorBoard(log_every=2), t)
    writer = _Writer()
    hook._writer = writer
    for it in range(1, 6):
        t.iteration = it
        hook.after_step({"total": float(it), "l1": math.nan})
    # iterations 2 and 4: loss/total and the lr; NaN parts are skipped
    assert writer.scalars == [
        ("loss/total", 2.0, 2),
        ("lr/rest", 0.5, 2),
        ("loss/total", 4.0, 4),
        ("lr/rest", 0.5, 4),
    ]
    writer.scalars.clear()
    _epochs(t, [hook], [{"train/total": 3.0, "val/iou": math.nan}])
    assert writer.scalars == [("train/total", 3.0, 1)]
    hook.after_train()
    assert writer.closed and hook._writer is None


class _FixedNet(torch.nn.Module):
    """Replays one output dict per batch, in order."""

    def __init__(self, outputs: list[dict[str, torch.Tensor]]) -> None:
        super().__init__()
        self.outputs = outputs


def test_pair_validation_hand_values(tmp_path: Path) -> None:
    # batch 1: a positive predicted exactly (IoU 1) and a negative; batch 2: a positive with
    # IoU 1/7 ([0,0,.5,.5] vs [.25,.25,.75,.75]). Mean over positives (1 + 1/7) / 2.
    # Score logits +, +, − against labels 1, 0, 1: only the first has the label's sign (1/3).
    batches = [
        {
            "search_box": torch.tensor([[0.1, 0.1, 0.2, 0.2], [0.0, 0.0, 0.0, 0.0]]),
            "label": torch.tensor([1.0, 0.0]),
        },
        {"search_box": torch.tensor([[0.25, 0.25, 0.5, 0.5]]), "label": torch.tensor([1.0])},
    ]
    outs = [
        {
            "boxes_xyxy": torch.tensor([[0.1, 0.1, 0.3, 0.3], [0.0, 0.0, 1.0, 1.0]]),
            "score_logits": torch.tensor([2.0, 1.0]),
        },
        {"boxes_xyxy": torch.tensor([[0.0, 0.0, 0.5, 0.5]]), "score_logits": torch.tensor([-1.0])},
    ]
    t = StandIn(tmp_path, epochs=4)
    t.model = _FixedNet(outs)  # type: ignore[attr-defined]
    t.loader = lambda ds, drop_last: batches  # type: ignore[attr-defined]
    t.forward = lambda batch, net: net.outputs.pop(0)  # type: ignore[attr-defined]

    class _Set:
        def __init__(self) -> None:
            self.epochs: list[int] = []

        def set_epoch(self, e: int) -> None:
            self.epochs.append(e)

    ds = _Set()
    hook = _attach(PairValidation(ds, every=2), t)  # type: ignore[arg-type]
    rows = [{}, {}]
    _epochs(t, [hook], rows)
    assert "val/iou" not in t.history[0]  # epoch 1: not due
    row = t.history[1]
    assert row["val/iou"] == pytest.approx((1 + 1 / 7) / 2, abs=1e-5)  # float32 IoU
    assert row["val/score_acc"] == pytest.approx(1 / 3)
    assert ds.epochs == [0] and not t.model.training  # type: ignore[attr-defined]


def test_tracker_validation_keeps_the_first_sequences_and_its_schedule(tmp_path: Path) -> None:
    hook = TrackerValidation(["a", "b", "c"], max_sequences=2, every=3)  # type: ignore[list-item]
    assert hook.sequences == ["a", "b"]
    assert TrackerValidation(["a", "b"], 0, 3).sequences == ["a", "b"]  # type: ignore[list-item]
    t = StandIn(tmp_path, epochs=4)
    _attach(hook, t)
    calls: list[int] = []
    hook.evaluate = lambda: calls.append(t.epoch) or {"val/ao": 0.5}  # type: ignore[method-assign]
    _epochs(t, [hook], [{}] * 4)
    assert calls == [3, 4] and t.history[2]["val/ao"] == 0.5 and "val/ao" not in t.history[1]


# -- the hooks inside Trainer.fit ------------------------------------------------------------------


def _tiny_trainer(tmp_path: Path, tiny: tuple[str, ...], *over: str, hooks=None):  # type: ignore[no-untyped-def]
    from tirdtrack.models import build_model
    from tirdtrack.train import Trainer

    cfg = load_config(
        CONFIGS / "stark_t_fast.yaml",
        [*tiny, "train.epochs=3", "train.samples_per_epoch=4", "data.val=[]", *over],
    )
    torch.manual_seed(0)
    model = build_model(cfg.model)
    ds = synthetic_pairs(cfg, model, 4, seed=1, train=True)
    run = tmp_path / "run"
    run.mkdir(parents=True)
    return Trainer(cfg, model, ds, None, run, torch.device("cpu"), hooks=hooks)


def test_default_hooks_follow_the_config(tmp_path: Path, tiny) -> None:  # type: ignore[no-untyped-def]
    names = [type(h).__name__ for h in _tiny_trainer(tmp_path, tiny).hooks]
    # no val set, tensorboard off (TINY): checkpoints, best and the log only
    assert names == ["BestCheckpoint", "MetricsLog", "PeriodicCheckpoint"]
    tr = _tiny_trainer(
        tmp_path / "b",
        tiny,
        "train.tensorboard=true",
        "train.keep_best=false",
        "train.early_stop_patience=2",
    )
    assert [type(h).__name__ for h in tr.hooks] == [
        "TensorBoard",
        "MetricsLog",
        "EarlyStop",
        "PeriodicCheckpoint",
    ]
    assert all(h.trainer is tr for h in tr.hooks)
    with pytest.raises(ValueError, match="early_stop_patience"):
        load_config(CONFIGS / "stark_t_fast.yaml", ["train.early_stop_patience=-1"])


class Recorder(Hook):
    def __init__(self) -> None:
        self.events: list[str] = []

    def before_train(self) -> None:
        self.events.append(f"before_train@{self.trainer.epoch}")

    def before_epoch(self) -> None:
        self.events.append("before_epoch")

    def after_step(self, parts: dict[str, float]) -> None:
        self.events.append(f"step{self.trainer.iteration}")

    def after_epoch(self, row: dict[str, float]) -> None:
        assert row is self.trainer.history[-1] and row["epoch"] == self.trainer.epoch
        self.events.append(f"after_epoch{self.trainer.epoch}")

    def after_train(self) -> None:
        self.events.append("after_train")


def test_fit_calls_the_hooks_in_order(tmp_path: Path, tiny) -> None:  # type: ignore[no-untyped-def]
    rec = Recorder()
    tr = _tiny_trainer(tmp_path, tiny, hooks=[rec])
    res = tr.fit(until_epoch=2)
    assert rec.events == [
        "before_train@0",
        "before_epoch",
        "step1",
        "step2",
        "after_epoch1",
        "before_epoch",
        "step3",
        "step4",
        "after_epoch2",
        "after_train",
    ]
    assert res.final_checkpoint is None and res.epochs_done == 2  # until_epoch: no final.pt

    class Stop(Hook):
        def after_epoch(self, row: dict[str, float]) -> None:
            self.trainer.stop_requested = True

    rec2 = Recorder()
    tr2 = _tiny_trainer(tmp_path / "s", tiny, hooks=[Stop(), rec2])
    res2 = tr2.fit()
    assert res2.epochs_done == 1 and res2.stopped_early and res2.final_checkpoint is not None
    assert rec2.events[-2:] == ["after_epoch1", "after_train"]


def test_a_failing_hook_calls_on_epoch_error_and_after_train(tmp_path: Path, tiny) -> None:  # type: ignore[no-untyped-def]
    class Broken(Hook):
        def after_epoch(self, row: dict[str, float]) -> None:
            raise RuntimeError("broken validation")

    rec = Recorder()
    errors: list[int] = []
    rec.on_epoch_error = lambda: errors.append(rec.trainer.epoch)  # type: ignore[method-assign]
    tr = _tiny_trainer(tmp_path, tiny, hooks=[rec, Broken()])
    with pytest.raises(RuntimeError, match="broken validation"):
        tr.fit()
    assert errors == [1] and rec.events[-1] == "after_train"


def test_early_stop_ends_a_real_run_with_its_checkpoints(  # type: ignore[no-untyped-def]
    tmp_path: Path, tiny, sim_generator, monkeypatch
) -> None:
    from tirdtrack.models.checkpoint import read_checkpoint
    from tirdtrack.train import train

    scripted = {1: 0.40, 2: 0.30, 3: 0.35, 4: 0.9}  # patience 2: stop after epoch 3
    monkeypatch.setattr(
        TrackerValidation, "evaluate", lambda self: {"val/ao": scripted[self.trainer.epoch]}
    )
    over = [
        *tiny,
        "train.epochs=4",
        "train.val_every=1",
        "train.checkpoint_every=0",
        "train.early_stop_patience=2",
    ]
    cfg = load_config(CONFIGS / "stark_t_fast.yaml", over)
    res = train(cfg, out=tmp_path / "runs", base_dir=tmp_path, sim_generator=sim_generator)
    assert res.stopped_early and res.epochs_done == 3
    assert [r["val/ao"] for r in res.history] == [0.40, 0.30, 0.35]
    assert res.final_checkpoint is not None and res.final_checkpoint.name == "final.pt"
    assert read_checkpoint(res.final_checkpoint)["extra"]["epoch"] == 3
    assert [p.name for p in (res.run_dir / "checkpoints").iterdir()] == ["epoch_0003.pt"]
    assert read_checkpoint(res.run_dir / "best.pt")["extra"]["epoch"] == 1

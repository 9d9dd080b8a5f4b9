"""Trainer: a one-iteration smoke run of every stage config, run directories, exact resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from tirdtrack.config import load_config
from tirdtrack.models.checkpoint import read_checkpoint
from tirdtrack.train import latest_checkpoint, make_run_dir, parse_init, train

from .conftest import synthetic_pairs

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "train"
STAGES = sorted(p.name for p in CONFIGS.glob("*.yaml") if not p.name.startswith("base_"))


def test_every_stage_config_is_listed() -> None:
    for name in (
        "stark_t_fast",
        "tird_fast",
        "tird_fast_score",
        "stark_d_fast",
        "rgbd_fast",
        "tird_rgb_transfer_fast",
        "stark_t_r50",
        "tird_r50",
        "tird_r50_score",
        "stark_d_r50",
        "rgbd_r50",
        "tird_rgb_transfer_r50",
    ):
        assert f"{name}.yaml" in STAGES


@pytest.mark.parametrize("name", STAGES)
def test_one_iteration_smoke(name: str, tmp_path: Path, tiny, sim_generator) -> None:  # type: ignore[no-untyped-def]
    cfg = load_config(CONFIGS / name, list(tiny))
    # configs name real data as ../shared/data/... relative to the repository: give the run
    # folder the same neighbour
    base = tmp_path / "work"
    base.mkdir()
    shared = CONFIGS.parents[2] / "shared"
    uses_shared = any(s.path.startswith("../shared/") for s in (*cfg.data.train, *cfg.data.val))
    if uses_shared:
        if not shared.is_dir():
            pytest.skip(f"{name} trains on {shared}, which this checkout lacks")
        (tmp_path / "shared").symlink_to(shared)
    res = train(cfg, out=base / "runs", base_dir=base, sim_generator=sim_generator)
    assert res.epochs_done == 1 and res.final_checkpoint is not None
    assert list((base / "cache" / "sim").glob("train*/list.txt"))  # cache was generated
    row = res.history[-1]
    key = "train/score" if cfg.train.stage == "score" else "train/giou"
    assert torch.isfinite(torch.tensor(row[key]))
    assert "val/iou" in row and 0.0 <= row["val/iou"] <= 1.0
    assert 0.0 <= row["val/ao"] <= 1.0 and 0.0 <= row["val/sr50"] <= 1.0
    assert load_config(res.run_dir / "config.yaml") == cfg
    ckpt = read_checkpoint(res.final_checkpoint)
    assert ckpt["config"]["name"] == cfg.name
    lines = (res.run_dir / "metrics.jsonl").read_text().splitlines()
    assert json.loads(lines[-1])["epoch"] == 1.0


def test_run_dirs_are_numbered(tmp_path: Path) -> None:
    assert make_run_dir(tmp_path, "x").name == "x-001"
    assert make_run_dir(tmp_path, "x").name == "x-002"
    (tmp_path / "x-010").mkdir()
    assert make_run_dir(tmp_path, "x").name == "x-011"


def _params(path: Path) -> dict[str, torch.Tensor]:
    return read_checkpoint(path)["model_state"]


def test_resume_equals_uninterrupted(tmp_path: Path, tiny, sim_generator) -> None:  # type: ignore[no-untyped-def]
    # 2 epochs x 2 iterations; run A straight through, run B stopped after epoch 1 and resumed
    over = [
        *tiny,
        "train.epochs=2",
        "train.samples_per_epoch=4",
        "train.warmup_epochs=1",
        "train.checkpoint_every=1",
        "data.val=[]",
        "model.transformer.dropout=0.1",
    ]
    cfg = load_config(CONFIGS / "tird_fast.yaml", over)
    a = train(cfg, out=tmp_path / "a", base_dir=tmp_path, sim_generator=sim_generator)
    b = train(
        cfg, out=tmp_path / "b", base_dir=tmp_path, sim_generator=sim_generator, until_epoch=1
    )
    assert b.epochs_done == 1 and b.final_checkpoint is None
    assert latest_checkpoint(b.run_dir).name == "epoch_0001.pt"  # type: ignore[union-attr]
    c = train(None, resume=b.run_dir, base_dir=tmp_path, sim_generator=sim_generator)
    assert c.run_dir == b.run_dir and c.epochs_done == 2
    pa, pc = _params(a.final_checkpoint), _params(c.final_checkpoint)  # type: ignore[arg-type]
    assert pa.keys() == pc.keys()
    for k in pa:
        torch.testing.assert_close(pc[k], pa[k], rtol=0, atol=1e-6, msg=k)
    # the uninterrupted run really moved the weights, so equality is not trivial
    p1 = _params(b.run_dir / "checkpoints" / "epoch_0001.pt")
    assert any(not torch.equal(p1[k], pa[k]) for k in pa if pa[k].is_floating_point())
    assert [r["train/total"] for r in c.history] == pytest.approx(
        [r["train/total"] for r in a.history], abs=1e-6
    )
    # exactly one metrics row per epoch after the resume
    rows = [json.loads(line) for line in (c.run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1.0, 2.0]


def test_resume_drops_metrics_rows_logged_after_the_checkpoint(  # type: ignore[no-untyped-def]
    tmp_path: Path, tiny, sim_generator
) -> None:
    over = [*tiny, "train.epochs=2", "train.samples_per_epoch=4", "data.val=[]"]
    cfg = load_config(CONFIGS / "tird_fast.yaml", [*over, "train.checkpoint_every=1"])
    b = train(
        cfg, out=tmp_path / "b", base_dir=tmp_path, sim_generator=sim_generator, until_epoch=1
    )
    metrics = b.run_dir / "metrics.jsonl"
    # killed after logging epoch 2 but before its checkpoint was written
    metrics.write_text(metrics.read_text() + json.dumps({"epoch": 2.0, "train/total": 9.0}) + "\n")
    c = train(None, resume=b.run_dir, base_dir=tmp_path, sim_generator=sim_generator)
    rows = [json.loads(line) for line in metrics.read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1.0, 2.0] and rows[1]["train/total"] != 9.0
    assert rows == [json.loads(json.dumps(r, sort_keys=True)) for r in c.history]


def test_init_from_checkpoint_and_kind_check(tmp_path: Path, tiny, sim_generator) -> None:  # type: ignore[no-untyped-def]
    phase1 = train(
        load_config(CONFIGS / "stark_t_fast.yaml", list(tiny)),
        out=tmp_path / "r",
        base_dir=tmp_path,
        sim_generator=sim_generator,
    )
    src = _params(phase1.final_checkpoint)  # type: ignore[arg-type]
    cfg2 = load_config(CONFIGS / "tird_fast.yaml", [*tiny, "train.lr=0", "data.val=[]"])
    phase2 = train(
        cfg2,
        out=tmp_path / "r",
        init=f"thermal:{phase1.final_checkpoint}",
        base_dir=tmp_path,
        sim_generator=sim_generator,
    )
    dst = _params(phase2.final_checkpoint)  # type: ignore[arg-type]
    # lr 0: the thermal trunk sits unchanged in both streams (cross-modal initialisation)
    key = "streams.tir.backbone.body.0.0.weight"
    if key not in src:
        key = next(k for k in src if k.startswith("streams.tir.backbone.") and "weight" in k)
    torch.testing.assert_close(dst[key], src[key])
    torch.testing.assert_close(dst[key.replace(".tir.", ".depth.")], src[key])
    with pytest.raises(ValueError, match="expected KIND:PATH"):
        parse_init("weights.pt")
    with pytest.raises(ValueError, match="not the same architecture"):
        train(
            cfg2,
            out=tmp_path / "r",
            init=f"ckpt:{phase1.final_checkpoint}",
            base_dir=tmp_path,
            sim_generator=sim_generator,
        )


def test_init_ckpt_takes_an_exported_model(tmp_path: Path, tiny) -> None:  # type: ignore[no-untyped-def]
    # a shipped model (.safetensors + .json) can be trained further: ckpt: loads it whole
    from tirdtrack.models import build_model, export_safetensors
    from tirdtrack.train.run import apply_init

    cfg = load_config(CONFIGS / "stark_t_fast.yaml", list(tiny))
    torch.manual_seed(1)
    src = build_model(cfg.model)
    path = export_safetensors(tmp_path / "m.safetensors", src, cfg.model)
    torch.manual_seed(2)
    dst = build_model(cfg.model)
    key = next(k for k, v in dst.state_dict().items() if v.is_floating_point() and v.numel() > 8)
    assert not torch.equal(dst.state_dict()[key], src.state_dict()[key])
    summary = apply_init(dst, f"ckpt:{path}", ())
    assert summary.startswith("loaded ")
    for k, v in src.state_dict().items():
        torch.testing.assert_close(dst.state_dict()[k], v, rtol=0, atol=0)
    other = load_config(CONFIGS / "tird_fast.yaml", list(tiny))
    with pytest.raises(ValueError, match="not the same architecture"):
        apply_init(build_model(other.model), f"ckpt:{path}", ())


def test_learning_curves_png(tmp_path: Path) -> None:
    from tirdtrack.train import plot_learning_curves, read_metrics

    for name, n in (("p1", 3), ("p2", 2)):
        d = tmp_path / name
        d.mkdir()
        rows = [
            {
                "epoch": e + 1,
                "train/total": 2.0 / (e + 1),
                "train/giou": 0.5,
                "val/iou": 0.1 * e,
                "val/ao": 0.2,
            }
            for e in range(n)
        ]
        (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert len(read_metrics(tmp_path / "p1")) == 3
    out = plot_learning_curves([tmp_path / "p1", tmp_path / "p2"], tmp_path / "c.png")
    assert out.stat().st_size > 5000 and out.read_bytes()[:4] == b"\x89PNG"
    (tmp_path / "p1" / "metrics.jsonl").write_text("{bad\n")
    with pytest.raises(ValueError, match="line 1"):
        read_metrics(tmp_path / "p1")


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
@pytest.mark.parametrize("amp", ["bf16", "fp16"])
def test_amp_on_gpu(amp: str, tmp_path: Path, tiny, sim_generator) -> None:  # type: ignore[no-untyped-def]
    cfg = load_config(CONFIGS / "tird_fast.yaml", [*tiny, f"train.amp={amp}", "train.device=cuda"])
    res = train(cfg, out=tmp_path / "runs", base_dir=tmp_path, sim_generator=sim_generator)
    assert res.epochs_done == 1 and torch.isfinite(torch.tensor(res.history[-1]["train/total"]))
    extra = read_checkpoint(res.final_checkpoint)["extra"]  # type: ignore[arg-type]
    assert (extra["scaler"] is not None) == (amp == "fp16")


@pytest.mark.slow
def test_overfits_one_batch(tiny) -> None:  # type: ignore[no-untyped-def]
    # the whole chain (crops, targets, objective, groups, clipping) must carry a learning signal:
    # a tiny model repeatedly shown one batch moves from no overlap towards the targets (the
    # tiny sizes learn slowly; the real fast model reaches IoU ~0.68 in 40 steps, docs/training.md)
    from tirdtrack.models import build_model
    from tirdtrack.train import Trainer

    cfg = load_config(
        CONFIGS / "stark_t_fast.yaml",
        [
            *tiny,
            "train.lr=1e-3",
            "train.batch_size=4",
            "train.samples_per_epoch=4",
            "model.transformer.dropout=0",
            "train.backbone_lr_mult=1",
        ],
    )
    torch.manual_seed(0)
    model = build_model(cfg.model)
    ds = synthetic_pairs(cfg, model, 4, seed=1, train=False)
    from torch.utils.data import default_collate

    batch = default_collate([ds[i] for i in range(4)])
    trainer = Trainer(cfg, model, ds, None, Path("unused"), torch.device("cpu"))
    trainer.scheduler.step = lambda *a, **k: None  # type: ignore[method-assign]  # constant lr
    model.train()
    first = trainer.step(batch)
    for _ in range(100):
        last = trainer.step(batch)
    # (the centre head reads its box at the heat map's maximum, so an untrained one already
    # overlaps a little: the test asks for a clear gain, not a start from zero)
    assert first["iou"] < 0.2 and last["iou"] > first["iou"] + 0.1
    assert last["total"] < 0.75 * first["total"]


def test_best_checkpoint_is_the_best_validation(  # type: ignore[no-untyped-def]
    tmp_path: Path, tiny, sim_generator, monkeypatch
) -> None:
    from tirdtrack.train.hooks import TrackerValidation

    scripted = {1: 0.20, 2: 0.50, 3: 0.50, 4: 0.30}  # epoch 2 is best; a tie does not replace it
    monkeypatch.setattr(
        TrackerValidation, "evaluate", lambda self: {"val/ao": scripted[self.trainer.epoch]}
    )
    over = [*tiny, "train.epochs=4", "train.val_every=1", "train.keep_last=1"]
    cfg = load_config(CONFIGS / "stark_t_fast.yaml", over)
    res = train(cfg, out=tmp_path / "runs", base_dir=tmp_path, sim_generator=sim_generator)
    assert [r["val/ao"] for r in res.history] == [0.20, 0.50, 0.50, 0.30]
    best = read_checkpoint(res.run_dir / "best.pt")
    assert best["extra"]["epoch"] == 2
    # keep_last = 1 pruned epoch 2's own file; best.pt survives on its own and differs from final
    assert [p.name for p in (res.run_dir / "checkpoints").glob("*.pt")] == ["epoch_0004.pt"]
    pa, pb = _params(res.final_checkpoint), best["model_state"]  # type: ignore[arg-type]
    assert any(not torch.equal(pa[k], pb[k]) for k in pa if pa[k].is_floating_point())
    off = load_config(CONFIGS / "stark_t_fast.yaml", [*over, "train.keep_best=false"])
    res2 = train(off, out=tmp_path / "runs2", base_dir=tmp_path, sim_generator=sim_generator)
    assert not (res2.run_dir / "best.pt").exists()


def test_a_failing_validation_keeps_the_epoch_and_resume_finishes(  # type: ignore[no-untyped-def]
    tmp_path: Path, tiny, sim_generator, monkeypatch
) -> None:
    from tirdtrack.train.hooks import TrackerValidation

    def broken(self):  # type: ignore[no-untyped-def]
        raise RuntimeError("validation tracker broke")

    monkeypatch.setattr(TrackerValidation, "evaluate", broken)
    over = [*tiny, "train.epochs=2", "train.val_every=2", "train.checkpoint_every=0"]
    cfg = load_config(CONFIGS / "stark_t_fast.yaml", over)
    with pytest.raises(RuntimeError, match="validation tracker broke"):
        train(cfg, out=tmp_path / "runs", base_dir=tmp_path, sim_generator=sim_generator)
    run = tmp_path / "runs" / "stark_t_fast-001"
    kept = latest_checkpoint(run)
    assert kept is not None and kept.name == "epoch_0002.pt"  # checkpoint_every=0 saved none
    assert not (run / "final.pt").exists()
    # the kept epoch's training row is in its history, with the pair score but no tracker score
    hist = read_checkpoint(kept)["extra"]["history"]
    assert [r["epoch"] for r in hist] == [1.0, 2.0]
    assert "val/iou" in hist[-1] and "val/ao" not in hist[-1]
    monkeypatch.setattr(TrackerValidation, "evaluate", lambda self: {"val/ao": 0.5})
    res = train(None, resume=run, base_dir=tmp_path, sim_generator=sim_generator)
    assert res.epochs_done == 2 and res.final_checkpoint is not None
    torch.testing.assert_close(_params(res.final_checkpoint), _params(kept))
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1.0, 2.0]

"""Fine-tune a model on the user's annotated sequences, scored on a held-out part before and after.

``tirdtrack finetune DATASET --out DIR`` (``run_finetune``):

1. the annotated sequences (at least 2 frames with a box) are split: by default the last
   ``holdout_frac`` of every sequence's frames is held out (``split="frames"``, the one split a
   single long recording allows; ``gap_frames`` between the parts keep near-duplicate frames out
   of both), or the last sequences of the list (``split="sequences"``);
2. both parts are written as project sequences under ``DIR/data/{train,holdout}`` (only the
   modalities the model and the tracker read);
3. the starting model tracks the held-out part (``DIR/eval/before``); AO and SR@0.5 are scored;
4. the trainer's public entry point (:func:`tirdtrack.train.train`) trains the model further,
   initialised from it (``ckpt:``), with a lower learning rate and a short schedule;
5. the result is exported as ``DIR/<model>_finetuned.safetensors`` (with the starting model's
   tracker settings), tracks the held-out part (``DIR/eval/after``) and is scored the same way;
6. ``DIR/finetune.md`` and ``DIR/finetune.json`` hold both scores.

Every step keeps what it finished: a rerun with the same arguments reuses the split, skips
finished evaluations and resumes the training run from its last checkpoint.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from tirdtrack.config import (
    ExperimentConfig,
    TrackConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
)
from tirdtrack.core.sequence import Sequence as TrackSequence
from tirdtrack.eval.metrics import score_tracker
from tirdtrack.eval.report import load_runs
from tirdtrack.io.dataset import open_path, read_dataset, write_dataset_list
from tirdtrack.io.sequence_folder import write_sequence

__all__ = ["FinetuneConfig", "FinetuneResult", "HeldOutScore", "run_finetune", "split_frames"]

log = logging.getLogger(__name__)

_SPLIT_FILE = "split.json"


@dataclass(frozen=True)
class FinetuneConfig:
    """The fine-tuning recipe; defaults fit a short CPU run (minutes, not hours).

    Data settings follow the fast family's training (``configs/train/base_fast.yaml``: search
    jitter 3.6 / 0.5, pairs within 100 frames); the learning rate is a tenth of its from-scratch
    1e-3 (the weights are already trained) and the backbone learns at 0.1 × that.

    Attributes:
        split: ``"frames"`` (the last part of every sequence) or ``"sequences"`` (the last
            sequences of the dataset) are held out.
        holdout_frac: fraction of frames (or sequences) held out.
        gap_frames: frames dropped between the training and the held-out part (``"frames"``).
        epochs, samples_per_epoch, batch_size, lr, backbone_lr_mult, warmup_epochs: training.
        negative_prob: share of pairs whose search crop lacks the target (absent frames, other
            sequences): keeps the confidence meaningful.
        seed: data sampling and initialisation seed.
        num_threads: torch threads (0 = torch's default).
        device: ``"auto"``, ``"cpu"``, ``"cuda:0"``.
    """

    split: Literal["frames", "sequences"] = "frames"
    holdout_frac: float = 0.3
    gap_frames: int = 0
    epochs: int = 4
    samples_per_epoch: int = 512
    batch_size: int = 16
    lr: float = 1e-4
    backbone_lr_mult: float = 0.1
    warmup_epochs: float = 0.5
    negative_prob: float = 0.1
    seed: int = 0
    num_threads: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.split not in ("frames", "sequences"):
            raise ValueError(f"split must be 'frames' or 'sequences', got {self.split!r}")
        if not 0.0 < self.holdout_frac < 1.0:
            raise ValueError(f"holdout fraction must be in (0, 1), got {self.holdout_frac}")
        if self.gap_frames < 0:
            raise ValueError(f"gap_frames must be >= 0, got {self.gap_frames}")
        if self.epochs < 1 or self.samples_per_epoch < 1 or self.batch_size < 1:
            raise ValueError("epochs, samples_per_epoch and batch_size must be >= 1")


@dataclass(frozen=True)
class HeldOutScore:
    """A model's scores on the held-out part (GOT-10k AO and SR@0.5, pooled over frames)."""

    model: str
    ao: float
    sr50: float
    frames: int
    per_sequence: dict[str, float]


@dataclass(frozen=True)
class FinetuneResult:
    before: HeldOutScore
    after: HeldOutScore
    model: Path
    report: Path
    run_dir: Path


def _visible(seq: TrackSequence, a: int, b: int) -> int:
    return int(np.all(np.isfinite(seq.gt_xywh[a:b]), axis=1).sum())


def split_frames(n: int, holdout_frac: float, gap: int) -> tuple[range, range]:
    """``(train, holdout)`` frame ranges of an ``n``-frame sequence: the holdout is the last
    ``ceil(n · holdout_frac)`` frames, the ``gap`` frames before it belong to neither."""
    k = n - math.ceil(n * holdout_frac)
    return range(0, max(0, k - gap)), range(k, n)


def _write_part(
    seq: TrackSequence, frames: range, out: Path, modalities: tuple[str, ...], part: str
) -> None:
    meta = seq.meta
    a, b = frames.start, frames.stop
    new_meta = dataclasses.replace(
        meta,
        n_frames=b - a,
        t_ns=tuple(meta.t_ns[a:b]) if meta.t_ns else (),
        tir=meta.tir if "tir" in modalities else None,
        provenance={
            **dict(meta.provenance),
            "finetune": {"part": part, "source": str(seq.path), "frames": [a, b]},
        },
    )

    def stream(m: str) -> Iterable[np.ndarray] | None:
        if m not in modalities:
            return None
        return (np.asarray(seq.load(m, i)) for i in frames)

    per_frame = {k: v[a:b] for k, v in seq.per_frame.items()}
    write_sequence(
        out,
        new_meta,
        seq.gt_xywh[a:b],
        stream("tir"),
        stream("depth"),
        stream("rgb"),
        per_frame,
    )


def _prepare_data(
    sequences: Sequence[TrackSequence],
    data_dir: Path,
    cfg: FinetuneConfig,
    modalities: tuple[str, ...],
) -> tuple[list[TrackSequence], list[TrackSequence]]:
    """Write (or reuse) the training and held-out parts; returns them opened."""
    plan: dict[str, list[tuple[str, str, int, int]]] = {"train": [], "holdout": []}
    if cfg.split == "frames":
        for seq in sequences:
            tr, ho = split_frames(len(seq), cfg.holdout_frac, cfg.gap_frames)
            if _visible(seq, tr.start, tr.stop) < 2 or _visible(seq, ho.start, ho.stop) < 1:
                log.warning(
                    "%s: too few annotated frames on one side of the split; skipped", seq.name
                )
                continue
            plan["train"].append((seq.name, str(seq.path), tr.start, tr.stop))
            plan["holdout"].append((seq.name, str(seq.path), ho.start, ho.stop))
    else:
        k = max(1, math.ceil(len(sequences) * cfg.holdout_frac))
        if len(sequences) - k < 1:
            raise ValueError(
                f"split 'sequences' needs at least 2 annotated sequences, got {len(sequences)}"
            )
        for j, seq in enumerate(sequences):
            part = "holdout" if j >= len(sequences) - k else "train"
            plan[part].append((seq.name, str(seq.path), 0, len(seq)))
    if not plan["train"] or not plan["holdout"]:
        raise ValueError("nothing to fine-tune on: no sequence has annotated frames on both sides")
    want = {"split": dataclasses.asdict(cfg) | {"modalities": list(modalities)}, "plan": plan}
    want_json = json.loads(json.dumps(want))
    split_file = data_dir / _SPLIT_FILE
    if split_file.is_file():
        have = json.loads(split_file.read_text(encoding="utf-8"))
        if {k: have.get(k) for k in ("plan",)} != {"plan": want_json["plan"]} or have.get(
            "split", {}
        ).get("modalities") != want_json["split"]["modalities"]:
            raise ValueError(
                f"{data_dir}: holds another split (its {_SPLIT_FILE} differs); use another --out"
            )
    else:
        by_name = {s.name: s for s in sequences}
        for part, items in plan.items():
            root = data_dir / part
            root.mkdir(parents=True, exist_ok=True)
            for name, _src, a, b in items:
                folder = root / name
                if not (folder / "meta.json").is_file():
                    have_mods = tuple(m for m in modalities if by_name[name].has(m))
                    _write_part(by_name[name], range(a, b), folder, have_mods, part)
            write_dataset_list(root, [n for n, *_ in items])
        split_file.write_text(json.dumps(want, indent=1) + "\n", encoding="utf-8")
    return read_dataset(data_dir / "train"), read_dataset(data_dir / "holdout")


def _score(model: Path, holdout: Sequence[TrackSequence], out: Path, device: str) -> HeldOutScore:
    from tirdtrack.track.registry import TrackerSpec
    from tirdtrack.track.runner import run_dataset

    spec = TrackerSpec("net", model, device, {})
    run_dataset(spec, holdout, out, workers=1, progress=False)
    runs = load_runs(out, holdout)
    scores = score_tracker(runs)
    return HeldOutScore(
        model=str(model),
        ao=float(scores.ao),
        sr50=float(scores.sr.get(0.5, math.nan)),
        frames=int(sum(s.n_visible for s in scores.sequences)),
        per_sequence={s.name: float(s.ao) for s in scores.sequences},
    )


def _load_model(path: Path) -> tuple[Any, Any, dict[str, Any] | None]:
    """(net, model config, the tracker settings that travel with it)."""
    from tirdtrack.models import load_checkpoint, load_safetensors
    from tirdtrack.models.checkpoint import read_checkpoint, safetensors_track_config

    if path.suffix == ".safetensors":
        net, mcfg = load_safetensors(path)
        return net, mcfg, safetensors_track_config(path)
    full = read_checkpoint(path).get("config")
    track = full.get("track") if isinstance(full, dict) else None
    net, mcfg = load_checkpoint(path)
    return net, mcfg, dict(track) if isinstance(track, dict) else None


def _experiment(
    name: str,
    model_cfg: Any,
    track: dict[str, Any] | None,
    train_dir: Path,
    cfg: FinetuneConfig,
    overrides: Sequence[str],
    progress: bool,
) -> ExperimentConfig:
    data: dict[str, Any] = {
        "name": name,
        "model": config_to_dict(model_cfg),
        "data": {
            "train": [{"path": str(train_dir)}],
            "val": [],
            "max_gap": 100,
            "search_jitter": {"center": 3.6, "scale": 0.5},
            "negative_prob": cfg.negative_prob,
            "num_workers": 0,
        },
        "train": {
            "seed": cfg.seed,
            "epochs": cfg.epochs,
            "samples_per_epoch": cfg.samples_per_epoch,
            "batch_size": cfg.batch_size,
            "lr": cfg.lr,
            "backbone_lr_mult": cfg.backbone_lr_mult,
            "warmup_epochs": cfg.warmup_epochs,
            "min_lr_ratio": 0.1,
            "device": cfg.device,
            "num_threads": cfg.num_threads,
            "checkpoint_every": 1,
            "keep_last": 2,
            "keep_best": False,
            "val_every": 0,
            "val_ao": False,
            "tensorboard": False,
            "progress": progress,
        },
        "track": dict(track) if track else config_to_dict(TrackConfig()),
    }
    apply_overrides(ExperimentConfig, data, overrides)
    return config_from_dict(ExperimentConfig, data, "finetune")


def _find_run(runs_root: Path, name: str) -> Path | None:
    if not runs_root.is_dir():
        return None
    found = sorted(p for p in runs_root.iterdir() if p.is_dir() and p.name.startswith(f"{name}-"))
    return found[-1] if found else None


def _write_report(out: Path, res: dict[str, Any]) -> Path:
    b, a = res["before"], res["after"]
    lines = [
        "# Fine-tuning on annotated sequences",
        "",
        f"Held-out part: {b['frames']} annotated frames ({res['split']}).",
        "",
        "| model | AO | SR@0.5 |",
        "|---|---:|---:|",
        f"| before: `{Path(b['model']).name}` | {b['ao']:.3f} | {b['sr50']:.3f} |",
        f"| after: `{Path(a['model']).name}` | {a['ao']:.3f} | {a['sr50']:.3f} |",
        "",
        "| sequence | AO before | AO after |",
        "|---|---:|---:|",
    ]
    for name, v in b["per_sequence"].items():
        lines.append(f"| {name} | {v:.3f} | {a['per_sequence'].get(name, math.nan):.3f} |")
    path = out / "finetune.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "finetune.json").write_text(json.dumps(res, indent=1) + "\n", encoding="utf-8")
    return path


def run_finetune(
    dataset: str | Path,
    model: str | Path,
    out_dir: str | Path,
    cfg: FinetuneConfig = FinetuneConfig(),
    overrides: Sequence[str] = (),
    progress: bool = True,
) -> FinetuneResult:
    """Fine-tune ``model`` on the annotated sequences of ``dataset``; see the module docstring.

    Raises:
        ValueError: no annotated sequence, sequences without the model's modalities, a split
            that leaves one side empty, bad ``--set`` overrides, or an ``out_dir`` holding
            another split.
        FileNotFoundError: the model file is missing.
    """
    from tirdtrack.models.checkpoint import export_safetensors, load_checkpoint, save_checkpoint
    from tirdtrack.train import train

    model = Path(model)
    out = Path(out_dir)
    if not model.is_file():
        raise FileNotFoundError(f"{model}: model not found")
    net, model_cfg, track = _load_model(model)
    modalities = tuple(net.modalities)
    seqs = [s for s in open_path(dataset) if _visible(s, 0, len(s)) >= 2]
    if not seqs:
        raise ValueError(f"{dataset}: no sequence has at least 2 annotated frames")
    usable = [s for s in seqs if all(s.has(m) for m in modalities)]
    if not usable:
        raise ValueError(
            f"{dataset}: no annotated sequence has the model's modalities {list(modalities)}"
        )
    for s in seqs:
        if s not in usable:
            log.warning("%s: lacks one of %s; left out", s.name, list(modalities))
    out.mkdir(parents=True, exist_ok=True)
    # depth travels along where the sequence has it: the tracker's depth window reads it
    copy = tuple(dict.fromkeys((*modalities, "depth")))
    train_seqs, holdout = _prepare_data(usable, out / "data", cfg, copy)
    name = f"{model.stem}_finetune"
    if (
        cfg.negative_prob > 0
        and len(train_seqs) < 2
        and not any(s.absent.any() for s in train_seqs)
    ):
        # negatives come from absent frames or other sequences: one fully visible sequence has none
        log.info("one sequence, target always visible: training without negative pairs")
        cfg = dataclasses.replace(cfg, negative_prob=0.0)
    exp = _experiment(name, model_cfg, track, out / "data" / "train", cfg, overrides, progress)
    log.info("held-out part: %d sequences; scoring %s", len(holdout), model.name)
    before = _score(model, holdout, out / "eval" / "before", cfg.device)
    runs_root = out / "runs"
    run_dir = _find_run(runs_root, name)
    final = run_dir / "final.pt" if run_dir is not None else None
    if final is None or not final.is_file():
        if run_dir is not None and any((run_dir / "checkpoints").glob("epoch_*.pt")):
            log.info("resuming %s", run_dir)
            result = train(exp, out=runs_root, resume=run_dir)
        else:
            init = out / "init.pt"
            if not init.is_file():
                if model.suffix == ".safetensors":
                    save_checkpoint(init, net, model_cfg)
                else:
                    init = model
            result = train(exp, out=runs_root, init=f"ckpt:{init}")
        run_dir = result.run_dir
        final = result.final_checkpoint
        if final is None:
            raise RuntimeError(f"{run_dir}: training ended without final weights")
    tuned, tuned_cfg = load_checkpoint(final)
    exported = out / f"{model.stem}_finetuned.safetensors"
    export_safetensors(exported, tuned, tuned_cfg, track_config=config_to_dict(exp.track))
    after = _score(exported, holdout, out / "eval" / "after", cfg.device)
    res = {
        "dataset": str(dataset),
        "split": f"{cfg.split}, holdout {cfg.holdout_frac:g}, gap {cfg.gap_frames}",
        "train_sequences": [s.name for s in train_seqs],
        "train_frames": int(sum(len(s) for s in train_seqs)),
        "before": dataclasses.asdict(before),
        "after": dataclasses.asdict(after),
        "config": dataclasses.asdict(cfg),
        "overrides": list(overrides),
        "run_dir": str(run_dir),
    }
    report = _write_report(out, res)
    return FinetuneResult(before, after, exported, report, Path(run_dir))

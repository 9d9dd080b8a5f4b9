"""``train``: the library function behind ``tirdtrack train`` (one stage of one experiment).

It sets up the process group under ``torchrun``, builds the model and applies the configured
weight initialisation, opens the datasets (simulating missing caches), creates or reuses the run
directory, and hands over to :class:`~tirdtrack.train.trainer.Trainer`.

Initialisation (``init``, ``KIND:PATH``):

- ``thermal:CKPT`` (alias ``phase1:``) — a phase-1 tirdtrack checkpoint (STARK-T, or the RGB
  phase-1 model for the RGB-transfer ablation); its single stream initialises every stream of
  the new model (paper §IV-D), plus ``train.init_parts``;
- ``stark:CKPT`` — an official STARK ``.pth.tar`` (the RGB-transfer variant);
- ``imagenet:FILE`` — a torchvision ImageNet state dict, into every backbone;
- ``nanotrack:PTH`` — a NanoTrack checkpoint (real RGB tracking, ``../shared/models/nanotrack``):
  its MobileNetV3 trunk into every stream of a ``nanotrack``/``nanotrack_v3`` model, adapters set
  to grey replication, the rest fresh (the first step of the transfer chain);
- ``ckpt:CKPT`` — a tirdtrack checkpoint of the *same* architecture, loaded whole (the score-head
  stage starts from the phase-2 model this way); only score-head tensors may be missing. An
  exported model (``.safetensors``, e.g. a shipped ``src/tirdtrack/assets/*.safetensors``) is
  read the same way, so a shipped model can be trained further with the train CLI.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import torch
import torch.distributed as dist

from tirdtrack.config.loader import load_config
from tirdtrack.config.schema import ExperimentConfig
from tirdtrack.data.sources import SimGenerator

from .runtime import DistInfo, resolve_device
from .trainer import (
    Trainer,
    TrainResult,
    latest_checkpoint,
    make_run_dir,
    write_resolved_config,
)

__all__ = ["INIT_KINDS", "apply_init", "parse_init", "setup_distributed", "train"]

log = logging.getLogger(__name__)

#: ``--init`` kind → the source kind ``tirdtrack.models.transfer`` must detect in the file.
INIT_KINDS = {
    "thermal": "ours",
    "phase1": "ours",
    "stark": "official",
    "imagenet": "torchvision",
    "nanotrack": "nanotrack",
    "ckpt": "ours",
}


def parse_init(text: str) -> tuple[str, Path]:
    """``"thermal:runs/x/final.pt"`` → ``("thermal", Path(...))``.

    Raises:
        ValueError: no ``KIND:`` prefix or an unknown kind.
    """
    kind, sep, path = text.partition(":")
    if not sep or kind not in INIT_KINDS or not path:
        raise ValueError(
            f"--init {text!r}: expected KIND:PATH with KIND one of {sorted(INIT_KINDS)}"
        )
    return kind, Path(path)


def apply_init(
    model: torch.nn.Module,
    init: str,
    parts: tuple[str, ...],
    streams: tuple[str, ...] = (),
) -> str:
    """Initialise ``model`` in place from ``init`` (``KIND:PATH``); returns a one-line summary.

    ``parts`` / ``streams`` (empty = every stream) narrow a ``thermal:``/``stark:``/``imagenet:``
    transfer; a ``ckpt:`` resume-style load always takes the whole model.
    """
    from tirdtrack.models.checkpoint import read_checkpoint
    from tirdtrack.models.transfer import read_source_state, transfer_weights

    kind, path = parse_init(init)
    if not path.is_file():
        raise FileNotFoundError(f"--init {init}: file not found: {path}")
    if kind == "ckpt":
        if path.suffix == ".safetensors":
            from tirdtrack.models import load_safetensors

            state = load_safetensors(path)[0].state_dict()
        else:
            state = read_checkpoint(path)["model_state"]
        own = model.state_dict()
        unexpected = sorted(set(state) - set(own))
        missing = sorted(k for k in set(own) - set(state) if not k.startswith("score_head."))
        bad = [k for k in state if k in own and state[k].shape != own[k].shape]
        if unexpected or missing or bad:
            raise ValueError(
                f"--init {init}: not the same architecture: unexpected {unexpected[:4]}, "
                f"missing {missing[:4]}, shape mismatch {bad[:4]}"
            )
        model.load_state_dict(state, strict=False)
        fresh = len(set(own) - set(state))
        return f"loaded {len(state)} tensors from {path} ({fresh} score-head tensors fresh)"
    _, detected = read_source_state(path)
    if detected != INIT_KINDS[kind]:
        raise ValueError(
            f"--init {init}: {path} is a {detected} file, but {kind}: expects {INIT_KINDS[kind]}"
        )
    return transfer_weights(model, path, parts=parts, streams=streams or None).summary()


def setup_distributed() -> DistInfo:
    """Join the ``torchrun`` process group if the environment describes one (else single)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return DistInfo()
    rank = int(os.environ["RANK"])
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if not dist.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        if backend == "nccl":
            torch.cuda.set_device(local)
        dist.init_process_group(backend=backend)
    return DistInfo(rank, world, local)


def _shared_run_dir(info: DistInfo, make: bool, out: Path, name: str) -> Path:
    """Rank 0 creates the run directory; every rank learns its path."""
    path = [str(make_run_dir(out, name)) if info.is_main and make else ""]
    if info.distributed:
        dist.broadcast_object_list(path, src=0)
    return Path(path[0])


def train(
    cfg: ExperimentConfig | None = None,
    out: str | Path = "runs",
    init: str | None = None,
    resume: str | Path | None = None,
    base_dir: str | Path | None = None,
    sim_generator: SimGenerator | None = None,
    until_epoch: int | None = None,
) -> TrainResult:
    """Run one training stage.

    Args:
        cfg: the resolved experiment config; with ``resume`` it may be ``None`` (the run's own
            ``config.yaml`` is used).
        out: root for new run directories (``<out>/<cfg.name>-NNN``).
        init: ``KIND:PATH`` weight initialisation (see the module docstring); ignored on resume.
        resume: a run directory to continue from its latest checkpoint.
        base_dir: folder relative dataset paths resolve against (default: working directory).
        sim_generator: override of the simulator used to fill ``sim_suite`` caches.
        until_epoch: stop after this epoch (to split a run; the schedule still spans
            ``train.epochs``).
    """
    from tirdtrack.data.build import model_pair_dataset, required_modalities
    from tirdtrack.data.sources import load_datasets
    from tirdtrack.models import build_model

    info = setup_distributed()
    if resume is not None:
        run_dir = Path(resume)
        saved = run_dir / "config.yaml"
        if not saved.is_file():
            raise FileNotFoundError(f"--resume {run_dir}: no config.yaml (not a run directory)")
        if cfg is None:
            cfg = load_config(saved)
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"--resume {run_dir}: no checkpoints/epoch_*.pt to resume")
    elif cfg is None:
        raise ValueError("train: a config is needed unless resuming")
    name = cfg.name or cfg.model.name
    if init is not None and resume is None:
        parse_init(init)  # a malformed --init fails before anything is built or written
    device = resolve_device(cfg.train.device, info.local_rank)
    if cfg.train.num_threads > 0:
        torch.set_num_threads(cfg.train.num_threads)
    torch.manual_seed(cfg.train.seed)
    model = build_model(cfg.model)
    if init is not None and resume is None:
        init_summary = apply_init(model, init, cfg.train.init_parts, cfg.train.init_streams)
    # sequences may lack the optional modalities (thermal-only real video for TIR-D)
    required = required_modalities(model)
    base = Path(base_dir) if base_dir is not None else None
    if info.distributed and not info.is_main:
        dist.barrier()  # rank 0 fills missing simulator caches first; the others then read them
    datasets, weights = load_datasets(cfg.data.train, required, base, sim_generator)
    negative = 0.5 if cfg.train.stage == "score" and cfg.data.negative_prob == 0 else None
    train_set = model_pair_dataset(
        cfg.data,
        model,
        cfg.model.encoding,
        datasets,
        weights,
        cfg.train.samples_per_epoch,
        cfg.train.seed,
        train=True,
        negative_prob=negative,
    )
    val_set = None
    val_sequences: list = []
    if cfg.data.val:
        vd, vw = load_datasets(cfg.data.val, required, base, sim_generator)
        val_set = model_pair_dataset(
            cfg.data,
            model,
            cfg.model.encoding,
            vd,
            vw,
            cfg.train.val_samples,
            cfg.train.seed + 1,
            train=False,
            negative_prob=negative,
        )
        val_sequences = [s for d in vd for s in d]
    if info.distributed and info.is_main:
        dist.barrier()
    # the run directory is created only once everything that can fail on bad input has passed
    if resume is None:
        run_dir = _shared_run_dir(info, True, Path(out), name)
    handler, old_level = _attach_log(run_dir, info)
    try:
        if info.is_main and resume is None:
            write_resolved_config(run_dir, cfg)
        if init is not None and resume is None:
            log.info(init_summary)
        trainer = Trainer(cfg, model, train_set, val_set, run_dir, device, info, val_sequences)
        if resume is not None:
            trainer.resume(ckpt)  # type: ignore[arg-type]
        log.info(
            "training %s (%s stage) in %s on %s, %d process(es), %d iterations/epoch",
            name,
            cfg.train.stage,
            run_dir,
            device,
            info.world_size,
            trainer.iters_per_epoch,
        )
        return trainer.fit(until_epoch)
    finally:
        if handler is not None:
            pkg = logging.getLogger("tirdtrack")
            pkg.removeHandler(handler)
            pkg.setLevel(old_level)
            handler.close()


def _attach_log(run_dir: Path, info: DistInfo) -> tuple[logging.Handler | None, int]:
    """Send the package's INFO log of rank 0 to ``run_dir/train.log``."""
    pkg = logging.getLogger("tirdtrack")
    old = pkg.level
    if not info.is_main:
        return None, old
    handler = logging.FileHandler(run_dir / "train.log", encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    handler.setLevel(logging.INFO)
    pkg.addHandler(handler)
    if old == logging.NOTSET or old > logging.INFO:
        pkg.setLevel(logging.INFO)
    return handler, old

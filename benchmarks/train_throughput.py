"""Training throughput (samples/s) and peak memory per config; prints a Markdown table.

For each config, in a fresh process (so peak RSS belongs to that config alone):

- **data**: samples/s of the pair pipeline alone (sample, load, joint crop, augment, encode), one
  process, no loader workers;
- **step**: samples/s of optimisation steps (forward, loss, backward, clip, AdamW, schedule) on
  pre-built batches, i.e. the model's cost without data loading;
- **train**: samples/s of ``Trainer.train_epoch`` end to end with ``--workers`` loader workers;
- **peak RSS**: the process's maximum resident set size after all three.

Data are simulator sequences from ``--data`` (a dataset folder, e.g. a ``tirdtrack simulate
--suite train`` output) or, without it, synthetic 256×192 sequences (``tirdtrack.data.synthetic``).

    .venv/bin/python benchmarks/train_throughput.py        # tird_fast, stark_t_fast, tird_r50
    .venv/bin/python benchmarks/train_throughput.py --data cache/sim/train --threads 1
    .venv/bin/python benchmarks/train_throughput.py --set train.channels_last=true
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import queue
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["tird_fast", "stark_t_fast", "tird_r50"]


def _measure(path: str, args: argparse.Namespace, queue: Any) -> None:
    import torch

    from tirdtrack.config import load_config
    from tirdtrack.config.schema import DatasetSpec
    from tirdtrack.data import (
        load_datasets,
        model_pair_dataset,
        required_modalities,
        synthetic_dataset,
    )
    from tirdtrack.models import build_model
    from tirdtrack.train.trainer import Trainer

    torch.set_num_threads(args.threads)
    over = [
        f"train.batch_size={args.batch}",
        "train.progress=false",
        "train.tensorboard=false",
        f"data.num_workers={args.workers}",
        "train.device=cpu",
        "train.amp=off",
        f"train.samples_per_epoch={args.batch * args.steps}",
        *args.set,
    ]
    cfg = load_config(path, over)
    torch.manual_seed(0)
    model = build_model(cfg.model)
    if args.data:
        datasets, weights = load_datasets([DatasetSpec(args.data)], required_modalities(model))
    else:
        datasets, weights = [synthetic_dataset(6, n_frames=120, width=256, height=192)], [1.0]
    n = args.batch * args.steps
    ds = model_pair_dataset(cfg.data, model, cfg.model.encoding, datasets, weights, n, seed=0)
    t0 = time.perf_counter()
    items = [ds[i] for i in range(n)]
    data_sps = n / (time.perf_counter() - t0)

    from torch.utils.data import default_collate

    batches = [default_collate(items[i : i + args.batch]) for i in range(0, n, args.batch)]
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, model, ds, None, Path(tmp), torch.device("cpu"))
        model.train()
        trainer.step(batches[0])  # warm-up (allocations, first-call overheads)
        t0 = time.perf_counter()
        for b in batches[1:]:
            trainer.step(b)
        step_sps = (len(batches) - 1) * args.batch / (time.perf_counter() - t0)
        row = trainer.train_epoch()
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    params = sum(p.numel() for p in model.parameters()) / 1e6
    queue.put(
        {
            "config": Path(path).stem,
            "params_m": params,
            "data": data_sps,
            "step": step_sps,
            "train": row["train/samples_per_s"],
            "rss": rss_mb,
            "sizes": f"{cfg.model.template_size}/{cfg.model.search_size}",
        }
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument(
        "--configs",
        nargs="+",
        default=[str(ROOT / "configs" / "train" / f"{c}.yaml") for c in DEFAULT],
    )
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--steps", type=int, default=8, help="batches per measurement")
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads")
    p.add_argument("--workers", type=int, default=1, help="loader workers for the 'train' column")
    p.add_argument("--data", help="dataset folder (default: synthetic 256x192 sequences)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="config override for every config, e.g. train.channels_last=true (repeatable)",
    )
    args = p.parse_args()
    ctx = mp.get_context("spawn")
    print(
        f"Machine: {platform.processor() or platform.machine()}, "
        f"{mp.cpu_count()} CPUs; batch {args.batch}, {args.threads} threads, "
        f"{args.workers} loader worker(s), data: {args.data or 'synthetic 256x192'}"
        f"{', set: ' + ' '.join(args.set) if args.set else ''}; load average "
        f"{os.getloadavg()[0]:.2f} at start\n"
    )
    print(
        "| config | crops | params (M) | data (samples/s) | step (samples/s) "
        "| train (samples/s) | peak RSS (MB) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|", flush=True)
    for path in args.configs:
        q = ctx.Queue()
        proc = ctx.Process(target=_measure, args=(path, args, q))
        proc.start()
        r = None
        while r is None:
            try:
                r = q.get(timeout=5.0)
            except queue.Empty:
                if not proc.is_alive():  # it died (its traceback is above): do not wait forever
                    raise SystemExit(
                        f"{path}: measurement failed (exit code {proc.exitcode})"
                    ) from None
        proc.join()
        # one row per config as soon as it is measured, so a slow config loses nothing before it
        print(
            f"| {r['config']} | {r['sizes']} | {r['params_m']:.2f} | {r['data']:.1f} "
            f"| {r['step']:.1f} | {r['train']:.1f} | {r['rss']:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()

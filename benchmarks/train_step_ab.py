"""Interleaved A/B of training-step variants: samples/s per variant and whether weights agree.

Every variant (a name and ``--set``-style overrides) gets a trainer built from the same initial
weights; their steps alternate on the same pre-built batches, so a shared machine's changing load
hits all variants alike (what a sequential ``train_throughput.py`` run cannot promise). Prints the
median step time per variant and whether its weights end bit-identical to the first variant's.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/train_step_ab.py \\
        configs/train/tird_fast.yaml --data cache/sim/train --steps 4 \\
        base:train.optimizer_impl=loop auto: cl:train.channels_last=true
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def main() -> None:
    import torch
    from torch.utils.data import default_collate

    from tirdtrack.config import load_config
    from tirdtrack.config.schema import DatasetSpec
    from tirdtrack.data import load_datasets, model_pair_dataset, required_modalities
    from tirdtrack.models import build_model
    from tirdtrack.train.trainer import Trainer

    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("config")
    p.add_argument("variants", nargs="+", help="NAME:KEY=VALUE,KEY=VALUE (overrides may be empty)")
    p.add_argument("--data", required=True, help="dataset folder (e.g. cache/sim/train)")
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--steps", type=int, default=4, help="timed steps per variant")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    base = [
        f"train.batch_size={args.batch}",
        "train.progress=false",
        "train.tensorboard=false",
        "train.device=cpu",
        "train.amp=off",
        f"train.samples_per_epoch={args.batch * (args.steps + 1)}",
    ]
    cfg = load_config(args.config, base)
    torch.manual_seed(0)
    model = build_model(cfg.model)
    datasets, weights = load_datasets([DatasetSpec(args.data)], required_modalities(model))
    n = args.batch * (args.steps + 1)
    ds = model_pair_dataset(cfg.data, model, cfg.model.encoding, datasets, weights, n, seed=0)
    items = [ds[i] for i in range(n)]
    batches = [default_collate(items[i : i + args.batch]) for i in range(0, n, args.batch)]
    trainers: dict[str, tuple[Trainer, list[float]]] = {}
    tmp = Path(tempfile.mkdtemp())
    for spec in args.variants:
        name, _, over = spec.partition(":")
        vcfg = load_config(args.config, base + [o for o in over.split(",") if o])
        torch.manual_seed(0)
        net = build_model(vcfg.model)
        trainer = Trainer(vcfg, net, ds, None, tmp, torch.device("cpu"))
        net.train()
        t0 = time.perf_counter()
        torch.manual_seed(1)
        trainer.step(batches[0])  # warm-up (and any compile)
        print(f"{name}: first step {time.perf_counter() - t0:.1f} s", flush=True)
        trainers[name] = (trainer, [])
    for i in range(1, args.steps + 1):
        for trainer, times in trainers.values():
            torch.manual_seed(1 + i)
            t0 = time.perf_counter()
            trainer.step(batches[i])
            times.append(time.perf_counter() - t0)
    first = next(iter(trainers))
    ref = trainers[first][0].model.state_dict()
    print(f"\n| variant | step (samples/s) | weights bit-identical to {first} |")
    print("|---|---:|---|")
    for name, (trainer, times) in trainers.items():
        med = sorted(times)[len(times) // 2]
        state = trainer.model.state_dict()
        same = all(torch.equal(state[k], ref[k]) for k in ref)
        print(f"| {name} | {args.batch / med:.2f} | {same} |")
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end; {Path(args.config).stem}")


if __name__ == "__main__":
    main()

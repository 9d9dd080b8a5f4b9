"""Per-frame latency, parameters and GFLOPs of tracker networks; prints a Markdown table.

Latency is what the tracker pays per frame with the template cached: search-branch backbones +
transformer + heads (``net.forward_search``), batch 1, ``--threads`` intra-op threads, eval mode,
no grad. Each model is timed in ``--rounds`` interleaved rounds of ``--iters`` calls after warm-up
and the median per-call time is reported (robust to other jobs sharing the CPU). GFLOPs come from
``torch.utils.flop_counter`` on the same call (multiply-add = 2 FLOPs; elementwise ops not counted).

    .venv/bin/python benchmarks/model_speed.py                     # stark_s50, tird_r50, tird_fast
    .venv/bin/python benchmarks/model_speed.py --configs configs/models/tird_fast.yaml \
        configs/models/tird_fast.yaml@model.backbone.name=mobilenet_v3_large   # variants: @k=v
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from tirdtrack.config import loader
from tirdtrack.models import build_model

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["stark_s50", "tird_r50", "tird_fast"]


def _inputs(net: torch.nn.Module, size: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return {m: torch.rand(1, net.in_channels[m], size, size, generator=g) for m in net.modalities}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="*", default=[f"configs/models/{n}.yaml" for n in DEFAULT])
    ap.add_argument("--set", action="append", default=[], help="override for every config")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    nets = {}
    for spec in args.configs:
        path, *extra = spec.split("@")
        cfg = loader.load_config(ROOT / path, [*args.set, *extra])
        net = build_model(cfg.model).eval()
        with torch.no_grad():
            cache = net.encode_template(_inputs(net, net.template_size))
        label = cfg.model.name + "".join(f" ({e.split('=', 1)[1]})" for e in extra)
        nets[label] = (net, cache, _inputs(net, net.search_size))
    times: dict[str, list[float]] = {name: [] for name in nets}
    with torch.no_grad():
        for net, cache, search in nets.values():
            for _ in range(3):
                net.forward_search(cache, search)
        for _ in range(args.rounds):
            for name, (net, cache, search) in nets.items():
                t0 = time.perf_counter()
                for _ in range(args.iters):
                    net.forward_search(cache, search)
                times[name].append((time.perf_counter() - t0) / args.iters * 1e3)
    base = statistics.median(times[next(iter(nets))])
    # Other jobs on a shared CPU change absolute figures a lot: say how busy it was.
    load1, load5, _ = os.getloadavg()
    print(
        f"_{os.cpu_count()}-CPU machine, load average {load1:.1f} (1 min) / {load5:.1f} (5 min) "
        f"at the end of timing; torch {torch.__version__}, {args.threads} threads_\n"
    )
    print(
        f"| model | modalities | backbone | template/search px | params (M) | weights fp32 (MB) "
        f"| GFLOPs/frame | latency ms (median, {args.threads} thr) | × first |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, (net, cache, search) in nets.items():
        params = sum(p.numel() for p in net.parameters())
        size_mb = sum(t.numel() * t.element_size() for t in net.state_dict().values()) / 1e6
        counter = FlopCounterMode(display=False)
        # The flop counter's module tracker needs autograd on (it hooks grad functions).
        with counter:
            net.forward_search(cache, search)
        gflops = counter.get_total_flops() / 1e9
        med = statistics.median(times[name])
        bb = net.streams[net.modalities[0]].backbone.name
        print(
            f"| {name} | {'+'.join(net.modalities)} | {bb} | {net.template_size}/"
            f"{net.search_size} | {params / 1e6:.2f} | {size_mb:.1f} | {gflops:.2f} | "
            f"{med:.1f} (min {min(times[name]):.1f}) | {med / base:.2f} |"
        )


if __name__ == "__main__":
    main()

"""Trackers on the project's real thermal validation data; prints Markdown tables.

Real validation data (never trained on; `../shared/data`, README there):

- ``birds_right`` / ``birds_left``: VOT-TIR "birds", two people walking side by side (640×480
  8-bit AGC), the right-hand walker (the VOT target) and the left-hand one (PTB-TIR's second
  annotation) tracked as two sequences over the same frames;
- ``diamond``: RGBT234 "diamond", a small pedestrian among trees (630×460 AGC thermal);
- HIT-UAV val pairs (``--pairs``): for learned models, the mean IoU of the predicted box in the
  search crop over fixed validation pairs of the real drone images (crop IoU, as the trainer's
  ``val/iou``).

The two bird sequences and diamond are assembled as a dataset of symbolic links in ``--cache``
(the data stays in ``../shared``). Trackers are ``NAME=SPEC`` with SPEC ``nanotrack``, ``mil``,
``hotblob`` or a model file (``.safetensors`` / ``.pt``)::

    .venv/bin/python benchmarks/real_thermal.py NanoTrack=nanotrack \
        STARK-T=src/tirdtrack/assets/stark_t_fast.safetensors --pairs --threads 1

Results go to ``--results`` (``<results>/<NAME>``; finished sequences are reused by the runner),
the report to ``<results>/report``.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"


def build_real_val(cache: Path) -> Path:
    """The real validation dataset (symbolic links into ``../shared/data``) in ``cache``."""
    from tirdtrack.io.dataset import write_dataset_list

    birds = SHARED / "vottir_birds" / "birds"
    diamond = SHARED / "rgbt234_diamond"
    for p in (birds, diamond):
        if not p.is_dir():
            raise FileNotFoundError(f"{p}: real validation data missing")
    cache.mkdir(parents=True, exist_ok=True)

    def link(dst: Path, src: Path) -> None:
        if dst.is_symlink() or dst.exists():
            if dst.resolve() == src.resolve():
                return
            dst.unlink()
        dst.symlink_to(src)

    link(cache / "birds_right", birds)
    left = cache / "birds_left"
    left.mkdir(exist_ok=True)
    link(left / "img", birds / "img")
    link(left / "groundtruth_rect.txt", birds / "groundtruth_left.txt")
    link(cache / "diamond", diamond)
    write_dataset_list(cache, ["birds_right", "birds_left", "diamond"])
    return cache


def _spec(text: str):
    from tirdtrack.track.registry import TrackerSpec

    if text in ("nanotrack", "mil", "hotblob", "identity"):
        return TrackerSpec(text)
    return TrackerSpec("net", checkpoint=text)


def hituav_pair_iou(model_path: str, n_pairs: int = 512, seed: int = 0) -> float:
    """Mean crop IoU of a model's box on ``n_pairs`` fixed HIT-UAV val pairs (positives only)."""
    from tirdtrack.config.schema import DataConfig, JitterConfig
    from tirdtrack.core.boxes import torch_box_iou
    from tirdtrack.data.build import model_pair_dataset, required_modalities
    from tirdtrack.io.coco import read_coco_sequences
    from tirdtrack.models import load_checkpoint, load_safetensors
    from tirdtrack.train.objective import gt_xyxy_clamped

    path = Path(model_path)
    net, cfg = load_safetensors(path) if path.suffix == ".safetensors" else load_checkpoint(path)
    net.eval()
    seqs = read_coco_sequences(SHARED / "hituav_person" / "val.json")
    # the fast family's training jitter (base_fast.yaml): the target may sit off the crop centre
    data_cfg = DataConfig(search_jitter=JitterConfig(3.6, 0.5))
    if any(m != "tir" for m in required_modalities(net)):
        return math.nan  # a model that needs depth: the pairs are thermal only
    ds = model_pair_dataset(
        data_cfg, net, cfg.encoding, [seqs], [1.0], n_pairs, seed, train=False, negative_prob=0.0
    )
    ious = []
    with torch.inference_mode():
        for start in range(0, n_pairs, 32):
            items = [ds[i] for i in range(start, min(start + 32, n_pairs))]
            batch = torch.utils.data.default_collate(items)
            out = net(
                batch["template"],
                batch["search"],
                batch["template_mask"],
                batch["search_mask"],
                batch.get("template_present"),
                batch.get("search_present"),
            )
            gt = gt_xyxy_clamped(batch["search_box"].float())
            ious.append(torch_box_iou(out["boxes_xyxy"].float(), gt))
    return float(torch.cat(ious).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trackers", nargs="+", help="NAME=SPEC (nanotrack, mil, hotblob, a model)")
    ap.add_argument("--cache", type=Path, default=ROOT / "cache" / "real_val")
    ap.add_argument("--results", type=Path, default=ROOT / "results" / "real_val")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--pairs", action="store_true", help="also HIT-UAV val crop IoU (models)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    torch.set_num_threads(args.threads)
    from tirdtrack.eval.report import evaluate_results, write_report
    from tirdtrack.io.dataset import read_dataset
    from tirdtrack.track.runner import run_dataset

    data = build_real_val(args.cache)
    seqs = read_dataset(data)
    named = {}
    for item in args.trackers:
        name, _, spec = item.partition("=")
        named[name] = spec
    for name, spec in named.items():
        t0 = time.perf_counter()
        run_dataset(_spec(spec), seqs, args.results / name, progress=False)
        logging.warning("%s: %.0f s", name, time.perf_counter() - t0)
    report = evaluate_results({n: args.results / n for n in named}, seqs, dataset="real_val")
    write_report(report, args.results / "report")
    names = [s.name for s in seqs]
    print(f"_real thermal val; {os.cpu_count()}-CPU machine, load {os.getloadavg()[0]:.1f}_\n")
    head = "| tracker | " + " | ".join(names) + " | AO (pooled) | mean of seq. AO | SR@0.5 | fps |"
    print(head)
    print("|---" * (len(names) + 5) + "|")
    for name in named:
        t = report.trackers[name]
        per_seq = {s.name: s.ao for s in t.sequences}
        per = " | ".join(f"{per_seq[s]:.3f}" for s in names)
        print(
            f"| {name} | {per} | {t.ao:.3f} | {t.ao_seq_mean:.3f} | {t.sr[0.5]:.3f} | {t.fps:.1f} |"
        )
    if args.pairs:
        print("\n| model | HIT-UAV val crop IoU (512 pairs) |\n|---|---|")
        for name, spec in named.items():
            if spec not in ("nanotrack", "mil", "hotblob", "identity"):
                print(f"| {name} | {hituav_pair_iou(spec):.3f} |")


if __name__ == "__main__":
    main()

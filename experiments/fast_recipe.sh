#!/usr/bin/env bash
# Reproduce the shipped fast-family models and the numbers in docs/results.md (CPU; see the
# epoch budget there). Every step is a plain tirdtrack command; seeds are fixed in the configs.
#   bash experiments/fast_recipe.sh [P1_EPOCHS] [P2_EPOCHS]
set -euo pipefail
cd "$(dirname "$0")/.."
P1_EPOCHS=${1:-8}
P2_EPOCHS=${2:-6}
T=.venv/bin/tirdtrack
RUNS=runs/recipe

# Phase 1: STARK-T (thermal only). The train/val suites are simulated into cache/sim on first use.
$T train configs/train/stark_t_fast.yaml --out "$RUNS" \
    --set train.epochs="$P1_EPOCHS" --set train.val_every=4 --set train.checkpoint_every=1 \
    --set model.encoding.tir_mode=per_crop
P1=$(ls -d "$RUNS"/stark_t_fast-* | tail -n 1)
# Phase 2: TIR-D, both streams from the thermal model, backbone lr = 0.1 x base.
$T train configs/train/tird_fast.yaml --out "$RUNS" --init "thermal:$P1/final.pt" \
    --set train.epochs="$P2_EPOCHS" --set train.warmup_epochs=1 --set train.val_every="$P2_EPOCHS" \
    --set train.checkpoint_every=1 --set train.num_threads=1 --set model.encoding.tir_mode=per_crop
P2=$(ls -d "$RUNS"/tird_fast-* | tail -n 1)

# Ship: safetensors + config JSON (src/tirdtrack/assets, used by `tirdtrack demo`).
$T model export "$P1/final.pt" src/tirdtrack/assets/stark_t_fast.safetensors
$T model export "$P2/final.pt" src/tirdtrack/assets/tird_fast.safetensors

# Simulated test suite (seed 0; never used for training or selection) and the comparison.
[ -f cache/sim/test/list.txt ] || $T simulate --suite test --seed 0 --sequences 18 --frames 250 \
    --out cache/sim/test
R=results/fast
$T track --model src/tirdtrack/assets/tird_fast.safetensors --dataset cache/sim/test --out $R/tird_fast
$T track --model src/tirdtrack/assets/stark_t_fast.safetensors --dataset cache/sim/test --out $R/stark_t_fast
$T track --tracker hotblob --dataset cache/sim/test --out $R/hotblob
$T track --tracker identity --dataset cache/sim/test --out $R/identity
$T eval "TIR-D=$R/tird_fast" "STARK-T=$R/stark_t_fast" "HotBlob=$R/hotblob" \
    "Identity=$R/identity" --dataset cache/sim/test --out $R/report

# Real thermal check: RGBT234 "diamond" (thermal frames only; no depth exists for it).
D=../shared/data/rgbt234_diamond
$T track --model src/tirdtrack/assets/stark_t_fast.safetensors --dataset $D --out $R/rgbt_stark_t
$T track --tracker hotblob --dataset $D --out $R/rgbt_hotblob
$T eval "STARK-T=$R/rgbt_stark_t" "HotBlob=$R/rgbt_hotblob" --dataset $D --out $R/rgbt_report

python3 -c "import pathlib; [print(p) for p in pathlib.Path('$R').glob('*report/report.md')]"

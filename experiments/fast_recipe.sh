#!/usr/bin/env bash
# Reproduce the shipped fast-family models and the numbers in docs/results.md (2-core CPU; the
# schedule is in configs/train/base_fast.yaml, seeds in the configs). Plain tirdtrack commands.
#   bash experiments/fast_recipe.sh            # everything, ~4.5 h on the 2-core CPU
# Jobs marked "side by side" each run on one torch thread, so two of them fill the two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
T=.venv/bin/tirdtrack
RUNS=runs/recipe
last() { ls -d "$RUNS/$1"-* | tail -n 1; }

# Phase 1: STARK-T (thermal only), 18 epochs x 2048 pairs. The train/val suites are simulated
# into cache/sim on first use. Side by side: the RGB phase-1 model of the RGB-D baseline (lit RGB
# suites in cache/sim/*_rgb; 12 epochs, two thirds of phase 1).
$T train configs/train/stark_t_fast.yaml --out "$RUNS" --set train.num_threads=1 &
$T train configs/train/rgb_fast.yaml --out "$RUNS" --set train.num_threads=1 \
    --set train.epochs=12 --set train.val_every=12 &
wait
P1=$(last stark_t_fast)
RGB=$(last rgb_fast)

# Phase 2: TIR-D, both streams from the thermal model, backbone lr = 0.1 x base, 12 epochs.
# Side by side: STARK-T continued for the same 12 epochs (equal budget for Table I).
$T train configs/train/tird_fast.yaml --out "$RUNS" --init "thermal:$P1/final.pt" &
$T train configs/train/stark_t_fast_equal.yaml --out "$RUNS" --init "ckpt:$P1/final.pt" &
wait
# Baselines at the same budget as TIR-D / STARK-T (30 epochs x 2048 pairs): STARK-D = phase 1 +
# a 12-epoch depth phase 2 (depth stream from the thermal model); RGB-D = RGB phase 1 (12) + 7
# epochs on lit RGB-D (both streams from the RGB model) + 11 more from that checkpoint (the runs
# behind docs/results.md were made in these two RGB-D steps; 18 in one go is the same budget).
$T train configs/train/stark_d_fast.yaml --out "$RUNS" --init "thermal:$P1/final.pt" \
    --set train.epochs=12 --set train.val_every=12 --set train.num_threads=1 \
    --set name=stark_d_fast_eq &
( $T train configs/train/rgbd_fast.yaml --out "$RUNS" --init "thermal:$RGB/final.pt" \
    --set train.epochs=7 --set train.val_every=7 --set train.num_threads=1 &&
  $T train configs/train/rgbd_fast.yaml --out "$RUNS" --init "ckpt:$(last rgbd_fast)/final.pt" \
    --set train.epochs=11 --set train.val_every=11 --set train.warmup_epochs=1 \
    --set train.num_threads=1 --set name=rgbd_fast_eq ) &
wait

# Ship: safetensors + config JSON (src/tirdtrack/assets, used by `tirdtrack demo`).
$T model export "$(last tird_fast)/final.pt" src/tirdtrack/assets/tird_fast.safetensors
$T model export "$(last stark_t_fast_equal)/final.pt" src/tirdtrack/assets/stark_t_fast.safetensors

# Simulated test suite (seed 0; never used for training or selection) and the comparison.
[ -f cache/sim/test/list.txt ] || $T simulate --suite test --seed 0 --sequences 18 --frames 250 \
    --out cache/sim/test
R=results/fast
$T track --model src/tirdtrack/assets/tird_fast.safetensors --dataset cache/sim/test --out $R/tird_fast
$T track --model src/tirdtrack/assets/stark_t_fast.safetensors --dataset cache/sim/test --out $R/stark_t_fast
$T track --model "$(last stark_d_fast_eq)/final.pt" --dataset cache/sim/test --out $R/stark_d_fast
$T track --model "$(last rgbd_fast_eq)/final.pt" --opt rgb_source=tir --dataset cache/sim/test \
    --out $R/rgbd_fast
$T track --tracker hotblob --dataset cache/sim/test --out $R/hotblob
$T track --tracker identity --dataset cache/sim/test --out $R/identity
$T eval "TIR-D=$R/tird_fast" "STARK-T=$R/stark_t_fast" "STARK-D=$R/stark_d_fast" \
    "RGB-D (TIR as colour)=$R/rgbd_fast" "HotBlob=$R/hotblob" "Identity=$R/identity" \
    --dataset cache/sim/test --out $R/report

# Darkness experiment: the first 9 test sequences (every scenario once) rendered with RGB under
# four lightings; RGB-D reads the visible image, TIR-D the thermal one.
for L in lit dim dark backlit; do
    D=cache/sim/test_$L
    [ -f $D/list.txt ] || $T simulate --suite test --seed 0 --sequences 9 --frames 250 --rgb $L \
        --out $D
    $T track --model "$(last rgbd_fast_eq)/final.pt" --dataset $D --out $R/dark/rgbd_$L
    $T track --model src/tirdtrack/assets/tird_fast.safetensors --dataset $D --out $R/dark/tird_$L
    $T eval "RGB-D=$R/dark/rgbd_$L" "TIR-D=$R/dark/tird_$L" --dataset $D --out $R/dark/report_$L
done

# Real thermal check: RGBT234 "diamond" (thermal frames only; no depth exists for it).
D=../shared/data/rgbt234_diamond
$T track --model src/tirdtrack/assets/stark_t_fast.safetensors --dataset $D --out $R/rgbt_stark_t
$T track --tracker hotblob --dataset $D --out $R/rgbt_hotblob
$T eval "STARK-T=$R/rgbt_stark_t" "HotBlob=$R/rgbt_hotblob" --dataset $D --out $R/rgbt_report

python3 -c "import pathlib; [print(p) for p in sorted(pathlib.Path('$R').rglob('report*/report.md'))]"

# Ablations (docs/results.md): RGB transfer and frozen trunks (k = 0), each a full phase 2.
$T train configs/train/tird_rgb_transfer_fast.yaml --out "$RUNS" --init "thermal:$RGB/final.pt" \
    --set train.val_every=12 &
$T train configs/train/tird_fast.yaml --out "$RUNS" --init "thermal:$P1/final.pt" \
    --set train.backbone_lr_mult=0.0 --set train.val_every=12 --set name=tird_fast_k0 &
wait
$T track --model "$(last tird_rgb_transfer_fast)/final.pt" --dataset cache/sim/test --out $R/tird_rgb_transfer
$T track --model "$(last tird_fast_k0)/final.pt" --dataset cache/sim/test --out $R/tird_k0
# The other ablations, each the phase-2 run above with one setting changed, two side by side:
# k = 1 and k = 0.01; the depth stream built fresh (only the TIR stream from the thermal model);
# channel replication instead of the adaptation layer; N_fus = 1 and 4 fusion-encoder layers
# (encoder layers present in the phase-1 model are copied, extra ones start fresh).
abl() { # name, --set arguments...
    local n=$1; shift
    $T train configs/train/tird_fast.yaml --out "$RUNS" --init "thermal:$P1/final.pt" \
        --set train.val_every=12 --set name="$n" "$@"
}
abl tird_fast_k1 --set train.backbone_lr_mult=1.0 &
abl tird_fast_k001 --set train.backbone_lr_mult=0.01 &
wait
abl tird_fast_depthfresh --set 'train.init_streams=[tir]' &
abl tird_fast_replicate --set model.input_layer=replicate &
wait
abl tird_fast_nfus1 --set model.transformer.enc_layers=1 &
abl tird_fast_nfus4 --set model.transformer.enc_layers=4 &
wait
A=()
for n in k1 k001 depthfresh replicate nfus1 nfus4; do
    $T track --model "$(last tird_fast_$n)/final.pt" --dataset cache/sim/test --out $R/tird_$n
    A+=("TIR-D $n=$R/tird_$n")
done
$T eval "TIR-D thermal k0.1=$R/tird_fast" "TIR-D RGB transfer=$R/tird_rgb_transfer" \
    "TIR-D thermal k0=$R/tird_k0" "${A[@]}" "STARK-T=$R/stark_t_fast" \
    --dataset cache/sim/test --out $R/report_abl

#!/usr/bin/env bash
# Reproduce the shipped fast-family models and the numbers in docs/results.md (2-core CPU; the
# schedule is in configs/train/base_fast.yaml, seeds in the configs). Plain tirdtrack commands.
#   bash experiments/fast_recipe.sh            # everything, ~6 h on the 2-core CPU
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

# Simulated test suite (seed 0; never used for training or selection) and Table I at the equal
# budget of 30 epochs x 2048 pairs (the run checkpoints themselves; the shipped models are the
# stage-3 ones at the end of this file).
[ -f cache/sim/test/list.txt ] || $T simulate --suite test --seed 0 --sequences 18 --frames 250 \
    --out cache/sim/test
R=results/fast
$T track --model "$(last tird_fast)/final.pt" --dataset cache/sim/test --out $R/tird_fast
$T track --model "$(last stark_t_fast_equal)/final.pt" --dataset cache/sim/test --out $R/stark_t_fast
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
    [ -f $D/list.txt ] || $T simulate --suite test --seed 0 --sequences 9 --frames 150 --rgb $L \
        --out $D
    $T track --model "$(last rgbd_fast_eq)/final.pt" --dataset $D --out $R/dark/rgbd_$L
    $T track --model "$(last tird_fast)/final.pt" --dataset $D --out $R/dark/tird_$L
    $T eval "RGB-D=$R/dark/rgbd_$L" "TIR-D=$R/dark/tird_$L" --dataset $D --out $R/dark/report_$L
done

python3 -c "import pathlib; [print(p) for p in sorted(pathlib.Path('$R').rglob('report*/report.md'))]"

# Ablations (docs/results.md): RGB transfer and frozen trunks (k = 0), each a full phase 2.
$T train configs/train/tird_rgb_transfer_fast.yaml --out "$RUNS" --init "thermal:$RGB/final.pt" \
    --set train.val_every=12 &
$T train configs/train/tird_fast.yaml --out "$RUNS" --init "thermal:$P1/final.pt" \
    --set train.backbone_lr_mult=0.0 --set train.val_every=12 --set name=tird_fast_k0 &
wait
$T track --model "$(last tird_rgb_transfer_fast)/final.pt" --dataset cache/sim/test --out $R/tird_rgb_transfer
# RGB transfer at Table I's budget: its RGB phase 1 had 12 epochs, so 6 more (12 + 12 + 6 = 30)
$T train configs/train/tird_rgb_transfer_fast.yaml --out "$RUNS" \
    --init "ckpt:$(last tird_rgb_transfer_fast)/final.pt" --set train.epochs=6 --set train.val_every=6 \
    --set train.warmup_epochs=1 --set train.num_threads=2 --set name=tird_rgb_transfer_fast_eq
$T track --model "$(last tird_rgb_transfer_fast_eq)/final.pt" --dataset cache/sim/test \
    --out $R/tird_rgb_transfer_eq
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

# Selection on the whole val suite (18 sequences; the test suite plays no part): every phase-2
# variant, then the tracker settings on the winner (window influence; depth window).
V=results/val
for n in tird_fast tird_fast_k1 tird_fast_k001 tird_fast_k0 tird_fast_depthfresh \
    tird_fast_replicate tird_fast_nfus1 tird_fast_nfus4; do
    $T track --model "$(last $n)/final.pt" --dataset cache/sim/val --out $V/$n
done
K0="$(last tird_fast_k0)/final.pt"
$T track --model "$K0" --opt window_influence=0.5 --dataset cache/sim/val --out $V/tird_fast_k0_wi0.5
$T track --model "$K0" --opt window_influence=0 --dataset cache/sim/val --out $V/tird_fast_k0_wi0
$T track --model "$K0" --opt depth_window_m=1.0 --dataset cache/sim/val --out $V/tird_fast_k0_dw1.0

# Stage 3, more scenes: the val winner (k = 0) and the baselines continued for 10 epochs on a
# 72-sequence train suite (its first 18 are the old suite), all with the same schedule.
[ -f cache/sim/train72/list.txt ] || $T simulate --suite train --sequences 72 --out cache/sim/train72
$T train configs/train/tird_fast_more.yaml --out "$RUNS" --init "ckpt:$K0" &
$T train configs/train/stark_t_fast_more.yaml --out "$RUNS" \
    --init "ckpt:$(last stark_t_fast_equal)/final.pt" &
wait
$T train configs/train/stark_d_fast_more.yaml --out "$RUNS" --init "ckpt:$(last stark_d_fast_eq)/final.pt"
for n in tird_fast_more stark_t_fast_more; do
    $T track --model "$(last $n)/final.pt" --dataset cache/sim/val --out $V/$n
    $T track --model "$(last $n)/final.pt" --opt depth_window_m=1.0 --dataset cache/sim/val \
        --out $V/${n}_dw1.0
done
$T eval "TIR-D k 0.1=$V/tird_fast" "TIR-D k 0=$V/tird_fast_k0" "TIR-D k 0 + dw=$V/tird_fast_k0_dw1.0" \
    "TIR-D stage 3=$V/tird_fast_more" "TIR-D stage 3 + dw=$V/tird_fast_more_dw1.0" \
    "STARK-T stage 3=$V/stark_t_fast_more" "STARK-T stage 3 + dw=$V/stark_t_fast_more_dw1.0" \
    --dataset cache/sim/val --out $V/report_select

# Ship the val winner (stage-3 TIR-D with the 1 m depth window), the stage-3 STARK-T (TIR-D's
# thermal-only twin at the same budget) and TIR-D's phase-1 STARK-T: safetensors + config JSON
# in src/tirdtrack/assets (used by `tirdtrack demo`).
A=src/tirdtrack/assets
$T model export "$(last tird_fast_more)/final.pt" $A/tird_fast.safetensors --set track.depth_window_m=1.0
$T model export "$(last stark_t_fast_more)/final.pt" $A/stark_t_fast.safetensors
$T model export "$P1/final.pt" $A/stark_t_fast_phase1.safetensors

# The shipped models on the test suite, with and without the depth window, and in the dark.
S=results/shipped
$T track --model $A/tird_fast.safetensors --dataset cache/sim/test --out $S/tird_fast
$T track --model $A/tird_fast.safetensors --opt depth_window_m=0 --dataset cache/sim/test --out $S/tird_fast_nodw
$T track --model "$K0" --opt depth_window_m=1.0 --dataset cache/sim/test --out $S/tird_k0_dw
$T track --model $A/stark_t_fast.safetensors --dataset cache/sim/test --out $S/stark_t_fast
$T track --model $A/stark_t_fast.safetensors --opt depth_window_m=1.0 --dataset cache/sim/test \
    --out $S/stark_t_fast_dw
$T track --model "$(last stark_d_fast_more)/final.pt" --dataset cache/sim/test --out $S/stark_d_fast
$T eval "TIR-D + depth window (shipped)=$S/tird_fast" "TIR-D=$S/tird_fast_nodw" \
    "STARK-T + depth window=$S/stark_t_fast_dw" "STARK-T=$S/stark_t_fast" "STARK-D=$S/stark_d_fast" \
    "TIR-D k 0, 30 epochs + depth window=$S/tird_k0_dw" "HotBlob=$R/hotblob" \
    --dataset cache/sim/test --out $S/report
for L in lit dim dark backlit; do
    $T track --model $A/tird_fast.safetensors --dataset cache/sim/test_$L --out $S/dark/tird_$L
    $T eval "RGB-D=$R/dark/rgbd_$L" "TIR-D=$S/dark/tird_$L" --dataset cache/sim/test_$L \
        --out $S/dark/report_$L
done

# Real thermal check: RGBT234 "diamond" (thermal frames only; no depth exists for it).
D=../shared/data/rgbt234_diamond
$T track --model $A/stark_t_fast.safetensors --dataset $D --out $S/rgbt_stark_t
$T track --tracker hotblob --dataset $D --out $S/rgbt_hotblob
$T eval "STARK-T=$S/rgbt_stark_t" "HotBlob=$S/rgbt_hotblob" --dataset $D --out $S/rgbt_report
python3 -c "import pathlib; [print(p) for p in sorted(pathlib.Path('$S').rglob('report*/report.md'))]"

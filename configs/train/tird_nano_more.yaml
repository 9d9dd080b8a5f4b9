# Phase 2, third leg (issue 15): the shipped TIR-D (tird_nano_long) trained on for 4 x 3072 more
# pairs on the current simulator (SIM_VERSION 3: depth images without wrapped far returns) with
# two train suites (seeds 0 and 1: 36 scenes instead of 18) and real thermal HIT-UAV people (no
# depth) at the weight of all simulated data; depth dropout 0.3:
#   tirdtrack train configs/train/tird_nano_more.yaml --init ckpt:runs/tird_nano_long-001/final.pt
# (The reported run was started for 6 epochs and re-spanned to 4 after epoch 1 to fit the
# session: the schedule's length edited in the checkpoint, then --resume.)
# A warm restart at 0.6 of the last leg's rate (rest 3e-4, trunks 6e-5), cosine to 1 % of it.
_base_: [../models/tird_nano.yaml, base_fast.yaml]
name: tird_nano_more
model:
  optional_modalities: [depth]
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 0.5}
    - {path: cache/sim/train_s1, sim_suite: train, sim_seed: 1, weight: 0.5}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  augment: {tir_agc_prob: 0.5, modality_dropout: {depth: 0.3}}
  num_workers: 0
train:
  epochs: 4
  samples_per_epoch: 3072
  lr: 3.0e-4
  backbone_lr_mult: 0.2
  warmup_epochs: 0.5
  checkpoint_every: 1
  keep_last: 12
  val_every: 4
  num_threads: 1

# Phase 2, continued (issue 15): the shipped TIR-D (tird_nano, 6 x 2048 pairs) trained on for
# 7 x 3072 more pairs with simulator v2, real thermal HIT-UAV people (no depth) at the
# same weight as all simulated data, and depth dropout 0.3:
#   tirdtrack train configs/train/tird_nano_long.yaml --init ckpt:runs/tird_nano-001/final.pt
# The run reported in docs/results.md also read the simulator-v1 train cache of the earlier runs
# (`{path: cache/sim/train, weight: 0.5}` beside v2 at 0.5; its runs/…/config.yaml has it): a
# fresh clone cannot make v1 any more, so this file trains on v2 alone.
# A warm restart at half the base rate (rest 5e-4, trunks 1e-4), cosine to 1 % of it.
_base_: [../models/tird_nano.yaml, base_fast.yaml]
name: tird_nano_long
model:
  optional_modalities: [depth]
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  augment: {tir_agc_prob: 0.5, modality_dropout: {depth: 0.3}}
  num_workers: 0
train:
  epochs: 7
  samples_per_epoch: 3072
  lr: 5.0e-4
  backbone_lr_mult: 0.2
  warmup_epochs: 1
  checkpoint_every: 1
  keep_last: 12
  val_every: 4
  num_threads: 1

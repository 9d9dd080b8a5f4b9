# Phase 1, continued (issue 15): the shipped phase-1 STARK-T (stark_t_nano, 3 x 4096 pairs) trained
# on for 8 x 4096 more pairs, now with simulator v2 (outdoor scenes, articulated people, AGC
# camera; issue 16), mixed 1:1 with real thermal HIT-UAV people:
#   tirdtrack train configs/train/stark_t_nano_long.yaml --init ckpt:runs/stark_t_nano-001/final.pt
# The run reported in docs/results.md also read the simulator-v1 train cache of the earlier runs
# (`{path: cache/sim/train, weight: 0.5}` beside v2 at 0.5; its runs/…/config.yaml has it): a
# fresh clone cannot make v1 any more, so this file trains on v2 alone.
# A warm restart at half phase 1's rate (rest 5e-4, trunk 1e-4), cosine to 1 % of it.
_base_: [../models/stark_t_nano.yaml, base_fast.yaml]
name: stark_t_nano_long
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  augment: {tir_agc_prob: 0.5}
  num_workers: 0
train:
  epochs: 8
  samples_per_epoch: 4096
  lr: 5.0e-4
  backbone_lr_mult: 0.2
  warmup_epochs: 1
  checkpoint_every: 1
  keep_last: 12
  val_every: 4
  num_threads: 1

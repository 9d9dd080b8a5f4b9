# Phase 1 (STARK-T), a distractor-aware leg: the shipped STARK-T
# (src/tirdtrack/assets/stark_t_fast.safetensors, the end of stark_t_nano -> stark_t_nano_long)
# trained on for 4 x 4096 pairs of two simulated train suites (36 scenes) and HIT-UAV's real
# people at a gentle rate, half of the positives distractor pairs (see tird_nano_distract.yaml):
#   tirdtrack train configs/train/stark_t_nano_distract.yaml --init ckpt:src/tirdtrack/assets/stark_t_fast.safetensors
_base_: [../models/stark_t_nano.yaml, base_fast.yaml]
name: stark_t_nano_distract
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 0.5}
    - {path: cache/sim/train_s1, sim_suite: train, sim_seed: 1, weight: 0.5}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  distractor_prob: 0.5
  augment: {tir_agc_prob: 0.5}
  num_workers: 0
train:
  epochs: 4
  samples_per_epoch: 4096
  lr: 1.5e-4
  backbone_lr_mult: 0.2
  warmup_epochs: 0.5   # AdamW moments start afresh
  channels_last: true
  checkpoint_every: 1
  keep_last: 6
  val_every: 4
  num_threads: 1

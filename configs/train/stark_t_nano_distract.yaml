# Phase 1 (STARK-T), a distractor-aware leg: the shipped STARK-T
# (src/tirdtrack/assets/stark_t_fast.safetensors, the end of stark_t_nano -> stark_t_nano_long)
# trained on for 3 x 4096 pairs of the simulated train suite and HIT-UAV's real people, half of
# the positives distractor-centred (see tird_nano_distract.yaml):
#   tirdtrack train configs/train/stark_t_nano_distract.yaml --init ckpt:src/tirdtrack/assets/stark_t_fast.safetensors
_base_: [../models/stark_t_nano.yaml, base_fast.yaml]
name: stark_t_nano_distract
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  distractor_prob: 0.5
  augment: {tir_agc_prob: 0.5}
  num_workers: 0
train:
  epochs: 3
  samples_per_epoch: 4096
  lr: 3.0e-4
  backbone_lr_mult: 0.2
  warmup_epochs: 0.25   # AdamW moments start afresh
  channels_last: true
  checkpoint_every: 1
  keep_last: 6
  val_every: 3
  num_threads: 1

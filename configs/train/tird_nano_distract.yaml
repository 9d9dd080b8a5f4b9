# Phase 2, a distractor-aware leg: the shipped TIR-D (src/tirdtrack/assets/tird_fast.safetensors,
# the end of tird_nano -> tird_nano_long) trained on for 4 x 3072 pairs of two simulated train
# suites (seeds 0 and 1, 36 scenes) and HIT-UAV's real people at a gentle rate, half of the
# positive pairs distractor pairs: another person beside the target (the simulator's bystanders,
# the other people of a HIT-UAV image), the search crop centred between the two, the label the
# target. Aimed at two walkers side by side, where every
# model of ours took the other walker within frames (VOT-TIR birds, docs/results.md):
#   tirdtrack train configs/train/tird_nano_distract.yaml --init ckpt:src/tirdtrack/assets/tird_fast.safetensors
# Its control is tird_nano_nodistract.yaml (the same leg with distractor_prob 0).
_base_: [../models/tird_nano.yaml, base_fast.yaml]
name: tird_nano_distract
model:
  optional_modalities: [depth]
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 0.5}
    - {path: cache/sim/train_s1, sim_suite: train, sim_seed: 1, weight: 0.5}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  distractor_prob: 0.5
  augment: {tir_agc_prob: 0.5, modality_dropout: {depth: 0.3}}
  num_workers: 0
train:
  epochs: 4
  samples_per_epoch: 3072
  lr: 1.5e-4
  backbone_lr_mult: 0.2
  warmup_epochs: 0.5   # AdamW moments start afresh
  channels_last: true
  checkpoint_every: 1
  keep_last: 6
  val_every: 4
  num_threads: 1

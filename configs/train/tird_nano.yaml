# Phase 2 of the real-thermal recipe (issue 15): TIR-D on NanoTrack's trunk, from phase 1
#   tirdtrack train configs/train/tird_nano.yaml --init thermal:<stark_t_nano run>/final.pt
# Both streams start from phase 1's thermal stream (trunk, projection and its grey adapter: the
# trunk was trained behind that adapter, a fresh one would feed it noise), the transformer and the
# centre head from phase 1; the modality embeddings and the depth half of the merge are new.
# Depth is optional: real thermal HIT-UAV people (no LiDAR) are mixed 1:1 with simulated TIR-D
# sequences, and 30 % of the depth crops of simulated samples are blanked and flagged absent
# (modality dropout), so the one model tracks with depth, without it, and through LiDAR dropouts.
_base_: [../models/tird_nano.yaml, base_fast.yaml]
name: tird_nano
model:
  optional_modalities: [depth]
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  augment: {tir_agc_prob: 0.5, modality_dropout: {depth: 0.3}}
train:
  epochs: 12
  samples_per_epoch: 2048
  backbone_lr_mult: 0.1
  warmup_epochs: 1
  init_parts: [backbone, proj, adapter, transformer, box_head, score_head]
  checkpoint_every: 1
  val_every: 4
  num_threads: 1

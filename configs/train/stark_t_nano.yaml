# Phase 1 of the real-thermal recipe (issue 15): STARK-T on NanoTrack's trunk, trained on
# simulated sequences mixed 1:1 with real thermal HIT-UAV people (CC BY 4.0; still-image pairs and
# pairs linked across nearby frames of one flight, io/coco.py):
#   tirdtrack train configs/train/stark_t_nano.yaml --init nanotrack:../shared/models/nanotrack/nanotrackv2.pth
# The trunk is pretrained on real tracking video, so it trains at k = 0.1 of the base rate
# (paper §IV-E); the projection, transformer and head start fresh at lr 1e-3. Half of the
# simulated samples are read the way 8-bit AGC video is (per crop), as every HIT-UAV sample is.
_base_: [../models/stark_t_nano.yaml, base_fast.yaml]
name: stark_t_nano
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  augment: {tir_agc_prob: 0.5}
train:
  epochs: 20
  samples_per_epoch: 4096
  backbone_lr_mult: 0.1
  warmup_epochs: 1
  checkpoint_every: 2
  keep_last: 10
  val_every: 4
  num_threads: 2

# Issue 16's check of the simulator: phase 1 STARK-T on simulated sequences ALONE (no real
# thermal image), from the NanoTrack V2 trunk (real RGB tracking weights, as every shipped model):
#   tirdtrack train configs/train/stark_t_simonly.yaml --init nanotrack:../shared/models/nanotrack/nanotrackv2.pth
# Same recipe as stark_t_nano.yaml without HIT-UAV; the current simulator's train suite. Scored
# on real thermal val by benchmarks/real_thermal.py; the model is kept as
# benchmarks/models/stark_t_simonly.safetensors so the figure can be re-measured elsewhere.
_base_: [../models/stark_t_nano.yaml, base_fast.yaml]
name: stark_t_simonly
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
  augment: {tir_agc_prob: 0.5}
  num_workers: 0
train:
  epochs: 3
  samples_per_epoch: 4096
  backbone_lr_mult: 0.1
  warmup_epochs: 1
  checkpoint_every: 1
  keep_last: 3
  val_every: 100
  num_threads: 1

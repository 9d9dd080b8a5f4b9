# Shared training settings of the ResNet-50 family (paper scale: 128/320 crops), STARK's recipe
# (stark.md §3.1: AdamW 1e-4, wd 1e-4, backbone 0.1x, clip 0.1, batch 16 per GPU) with the
# paper's warm-up (10 epochs) + cosine instead of STARK's step decay. Meant for a GPU.
data:
  train: [{path: cache/sim/train, sim_suite: train}]
  val: [{path: cache/sim/val, sim_suite: val}]
  max_gap: 200
  num_workers: 4
train:
  epochs: 100
  samples_per_epoch: 6000
  batch_size: 16
  lr: 1.0e-4
  backbone_lr_mult: 0.1
  weight_decay: 1.0e-4
  warmup_epochs: 10
  checkpoint_every: 10
  keep_last: 3
  val_every: 10
  val_samples: 1000

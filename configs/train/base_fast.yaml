# Shared training settings of the CPU "fast" family (MobileNetV3-small streams, 64/160 crops),
# sized for the 2-hour, 2-core CPU budget of issue 6 (throughput: docs/training.md). Stage files
# combine this with a model from configs/models/ and state only what differs.
data:
  train: [{path: cache/sim/train, sim_suite: train}]
  val: [{path: cache/sim/val, sim_suite: val}]
  max_gap: 100
  # STARK's centre jitter 4.5 belongs to search factor 5 (target centre always inside the crop);
  # scaled to this family's factor 4 so jittered targets do not fall out of the search crop
  search_jitter: {center: 3.6, scale: 0.5}
  num_workers: 1
train:
  epochs: 30
  samples_per_epoch: 2048
  batch_size: 16
  lr: 4.0e-4
  weight_decay: 1.0e-4
  warmup_epochs: 2
  min_lr_ratio: 0.01
  checkpoint_every: 5
  keep_last: 2
  val_every: 5
  val_samples: 512

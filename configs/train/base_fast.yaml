# Shared training settings of the CPU "fast" family (MobileNetV3-small streams, 64/160 crops),
# sized for the 2-hour, 2-core CPU budget of issue 6: at the ~9 samples/s measured on the shared
# 2-core CPU (docs/training.md), 12 + 12 epochs of 2048 samples are ~90 min of steps, plus ~5 min
# of simulation and ~6 tracker validations on 9 val sequences. Stage files combine this with a
# model from configs/models/ and state only what differs.
data:
  train: [{path: cache/sim/train, sim_suite: train}]
  val: [{path: cache/sim/val, sim_suite: val}]
  max_gap: 100
  # STARK's centre jitter 4.5 belongs to search factor 5 (target centre always inside the crop);
  # scaled to this family's factor 4 so jittered targets do not fall out of the search crop
  search_jitter: {center: 3.6, scale: 0.5}
  num_workers: 1
train:
  epochs: 12
  samples_per_epoch: 2048
  batch_size: 16
  lr: 4.0e-4
  weight_decay: 1.0e-4
  warmup_epochs: 1
  min_lr_ratio: 0.01
  checkpoint_every: 2
  keep_last: 2
  val_every: 6
  val_samples: 512
  val_ao_sequences: 9   # the first 9 of a suite hold every scenario once

# Shared training settings of the CPU "fast" family (MobileNetV3-small streams, 64/160 crops,
# centre head), sized for the 2-hour, 2-core CPU budget of issue 6: phase 1 (18 epochs of 2048
# at ~23 samples/s on one thread, beside another job) ~30 min, then phase 2 (12 epochs at
# ~8-12 samples/s on one thread, beside STARK-T's equal-budget continuation) ~45 min, plus
# tracker validations on 9 val sequences (docs/training.md, docs/results.md). Stage files combine this with a model from
# configs/models/ and state only what differs. lr 1e-3 (not STARK's 1e-4): the trunks start from
# scratch, and in a 300-step probe lr 1e-3 reached val-pair IoU 0.54 against 0.50 at 4e-4.
data:
  train: [{path: cache/sim/train, sim_suite: train}]
  val: [{path: cache/sim/val, sim_suite: val}]
  max_gap: 100
  # STARK's centre jitter 4.5 belongs to search factor 5 (target centre always inside the crop);
  # scaled to this family's factor 4 so jittered targets do not fall out of the search crop
  search_jitter: {center: 3.6, scale: 0.5}
  num_workers: 1
  # 10 % negatives (absent frames, other sequences): every heat-map cell of a negative is
  # background, which teaches the peak to fall when the target is gone
  negative_prob: 0.1
train:
  epochs: 18
  samples_per_epoch: 2048
  batch_size: 16
  lr: 1.0e-3
  weight_decay: 1.0e-4
  warmup_epochs: 1
  min_lr_ratio: 0.01
  checkpoint_every: 2
  keep_last: 2
  val_every: 6
  val_samples: 512
  val_ao_sequences: 9   # the first 9 of a suite hold every scenario once
track:
  lost_threshold: 0.1   # heat-map peak (sigmoid) below which the state is held

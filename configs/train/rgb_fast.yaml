# Phase 1 on RGB: the single-stream RGB source model for the RGB-transfer ablation and the RGB-D
# baseline in the fast family (no official STARK weights fit a MobileNetV3 trunk).
_base_: [stark_t_fast.yaml, ../models/rgb_fast.yaml]
name: rgb_fast
data:
  train: [{path: cache/sim/train_rgb, sim_suite: train, sim_rgb: lit}]
  val: [{path: cache/sim/val_rgb, sim_suite: val, sim_rgb: lit}]

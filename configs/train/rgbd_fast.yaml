# RGB-D baseline: RGB and (metric) depth streams, phase-2 recipe; initialise from an RGB phase-1
# model (configs/train/rgb_fast.yaml) with `--init thermal:<rgb run>/final.pt`.
_base_: [tird_fast.yaml, ../models/rgbd_fast.yaml]
name: rgbd_fast
data:
  train: [{path: cache/sim/train_rgb, sim_suite: train, sim_rgb: lit}]
  val: [{path: cache/sim/val_rgb, sim_suite: val, sim_rgb: lit}]

# RGB-D baseline at paper scale: RGB + metric depth streams, from official STARK-S50 weights:
#   tirdtrack train configs/train/rgbd_r50.yaml --init stark:STARKS_ep0500.pth.tar
_base_: tird_r50.yaml
name: rgbd_r50
model:
  name: rgbd_r50
  modalities: [rgb, depth]
data:
  train: [{path: cache/sim/train_rgb, sim_suite: train, sim_rgb: lit}]
  val: [{path: cache/sim/val_rgb, sim_suite: val, sim_rgb: lit}]

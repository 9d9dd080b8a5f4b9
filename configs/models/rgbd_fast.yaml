# RGB-D baseline: the same class with an RGB and a depth stream (metric depth, not min-max).
_base_: tird_fast.yaml
model:
  name: rgbd_fast
  modalities: [rgb, depth]

# STARK-D: the single-stream depth baseline at ResNet-50 scale.
_base_: tird_r50.yaml
model:
  name: stark_d_r50
  modalities: [depth]

# STARK-T: the single-stream thermal baseline / phase-1 model at ResNet-50 scale.
_base_: tird_r50.yaml
model:
  name: stark_t_r50
  modalities: [tir]

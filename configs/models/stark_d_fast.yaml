# Single-stream depth sibling of tird_fast.
_base_: tird_fast.yaml
model:
  name: stark_d_fast
  modalities: [depth]

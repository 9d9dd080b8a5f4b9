# Single-stream thermal sibling of tird_fast (phase-1 model for thermal transfer).
_base_: tird_fast.yaml
model:
  name: stark_t_fast
  modalities: [tir]

# Single-stream thermal sibling of tird_nano (the phase-1 model of the real-thermal recipe).
_base_: tird_nano.yaml
model:
  name: stark_t_nano
  modalities: [tir]

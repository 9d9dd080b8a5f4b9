# Phase 2 at paper scale: TIR-D (ResNet-50 streams, N_fus = 2) from the STARK-T phase-1 model:
#   tirdtrack train configs/train/tird_r50.yaml --init thermal:<stark_t_r50 run>/final.pt
_base_: [../models/tird_r50.yaml, base_r50.yaml]
name: tird_r50
train:
  epochs: 50

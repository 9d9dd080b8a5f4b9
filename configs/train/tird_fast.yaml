# Phase 2 (paper §IV-D/E): the TIR-D model initialised from phase 1 with
#   tirdtrack train configs/train/tird_fast.yaml --init thermal:<phase-1 run>/final.pt
# (the thermal trunk goes into both the TIR and the depth stream; adapters and fusion fresh),
# backbone lr = 0.1 x base, linear warm-up then cosine.
_base_: [../models/tird_fast.yaml, base_fast.yaml]
name: tird_fast
train:
  epochs: 12
  backbone_lr_mult: 0.1
  warmup_epochs: 2   # the fresh adapters and fusion layers need a gentle start (paper §IV-E)
  val_every: 4

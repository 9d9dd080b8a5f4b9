# Phase 2 (paper §IV-D/E): the TIR-D model initialised from phase 1 with
#   tirdtrack train configs/train/tird_fast.yaml --init thermal:<phase-1 run>/final.pt
# (the thermal trunk goes into both the TIR and the depth stream; adapters and fusion fresh),
# backbone lr = 0.1 x base, linear warm-up then cosine.
_base_: [../models/tird_fast.yaml, base_fast.yaml]
name: tird_fast
data:
  # 30 % of the samples as an 8-bit AGC camera would show them (read per crop), so the model
  # also serves AGC thermal video; phase 1 stays radiometric
  augment: {tir_agc_prob: 0.3}
train:
  epochs: 12
  backbone_lr_mult: 0.1
  warmup_epochs: 2   # the fresh adapters and fusion layers need a gentle start (paper §IV-E)
  val_every: 6
  num_threads: 1     # on 2 cores: one thread each for TIR-D and STARK-T's equal-budget run

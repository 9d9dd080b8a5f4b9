# STARK-T at TIR-D's training budget (paper Table I compares trackers at one budget): phase 1
# continued for as many samples as phase 2 gives TIR-D, with phase 2's schedule:
#   tirdtrack train configs/train/stark_t_fast_equal.yaml --init ckpt:<phase-1 run>/final.pt
_base_: tird_fast.yaml
name: stark_t_fast_equal
model:
  name: stark_t_fast
  modalities: [tir]

# Phase 2 on simulator version 4 (issue 16: "models trained for the real-thermal issue should use
# the new simulator"): the shipped TIR-D (src/tirdtrack/assets/tird_fast.safetensors, the end of
# tird_nano_distract) trained on for the same 4 x 3072 pairs as tird_nano_distract.yaml, now of
# the v4 train suites (seeds 0 and 1: glasses, carried objects, headwear, bending, the
# bolometer's lag) and HIT-UAV's real people, half of the positives distractor pairs:
#   tirdtrack train configs/train/tird_nano_v4.yaml --init ckpt:src/tirdtrack/assets/tird_fast.safetensors
# (cache/sim/train resolves to cache/sim/train-sim4 under SIM_VERSION 4.)
_base_: tird_nano_distract.yaml
name: tird_nano_v4

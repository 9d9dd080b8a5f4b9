# Phase 1 on simulator version 4: the shipped STARK-T (src/tirdtrack/assets/stark_t_fast.safetensors,
# the end of stark_t_nano_distract) trained on for the same 4 x 4096 pairs as
# stark_t_nano_distract.yaml, now of the v4 train suites and HIT-UAV (see tird_nano_v4.yaml):
#   tirdtrack train configs/train/stark_t_nano_v4.yaml --init ckpt:src/tirdtrack/assets/stark_t_fast.safetensors
_base_: stark_t_nano_distract.yaml
name: stark_t_nano_v4

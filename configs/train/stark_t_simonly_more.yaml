# Issue 16's sim-only check, trained further: the committed sim-only STARK-T
# (benchmarks/models/stark_t_simonly.safetensors, NanoTrack V3 trunk, 3 x 4096 simulated pairs)
# continued for 6 x 4096 more pairs of the same simulated train suite at a lower peak lr, still
# without any real image:
#   tirdtrack train configs/train/stark_t_simonly_more.yaml --init ckpt:benchmarks/models/stark_t_simonly.safetensors
# Kept only if it is better on val (real thermal val pooled AO and simulated val AO).
_base_: stark_t_simonly_v3trunk.yaml
name: stark_t_simonly_more
train:
  epochs: 6
  lr: 5.0e-4
  warmup_epochs: 0.25   # AdamW moments start afresh
  channels_last: true
  checkpoint_every: 1
  keep_last: 6

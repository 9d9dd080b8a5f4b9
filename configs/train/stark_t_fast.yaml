# Phase 1 (paper §IV-D, source-domain pre-training): single-stream thermal STARK-T, fast family.
# The trunk starts from scratch here (no ImageNet file on a fresh machine), so it trains at the
# full rate (k = 1); with `--init imagenet:FILE` set train.backbone_lr_mult=0.1.
_base_: [../models/stark_t_fast.yaml, base_fast.yaml]
name: stark_t_fast
train:
  backbone_lr_mult: 1.0

# Phase 1 at paper scale: STARK-T (thermal, ResNet-50), from ImageNet weights:
#   tirdtrack train configs/train/stark_t_r50.yaml --init imagenet:resnet50.pth
_base_: [../models/stark_t_r50.yaml, base_r50.yaml]
name: stark_t_r50

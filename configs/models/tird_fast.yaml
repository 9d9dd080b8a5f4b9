# CPU real-time TIR-D (the 256x192 Pocket2 image): two MobileNetV3-small trunks cut at stride 16
# (48 ch; picked by measured speed over -large, ~1.5x slower, and ResNet-18, ~2.5x slower), hidden
# 128, 2 fusion + 2 decoder layers, 64 px template (factor 2) and 160 px search (factor 4 → 10x10
# search tokens per modality). Trunks train fully with ordinary BatchNorm: the fast family starts
# from ImageNet or from scratch, where frozen identity statistics would normalise nothing.
# Figures in docs/models.md (benchmarks/model_speed.py).
_base_: tird_r50.yaml
model:
  name: tird_fast
  template_size: 64
  search_size: 160
  template_factor: 2.0
  search_factor: 4.0
  backbone: {name: mobilenet_v3_small, trainable: [all], frozen_bn: false}
  transformer: {d_model: 128, nhead: 4, enc_layers: 2, dec_layers: 2, dim_feedforward: 512,
                dropout: 0.1}
  head: {channels: 128, score_head: true, merge: sum}

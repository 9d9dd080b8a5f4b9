# CPU real-time TIR-D (the 256x192 Pocket2 image): two MobileNetV3-small trunks cut at stride 16
# (48 ch; picked by measured speed over -large, ~1.5x slower, and ResNet-18, ~2.5x slower), hidden
# 128, 2 fusion + 2 decoder layers, 64 px template (factor 2) and 160 px search (factor 4 → 10x10
# search tokens per modality). Trunks train fully with ordinary BatchNorm: the fast family starts
# from ImageNet or from scratch, where frozen identity statistics would normalise nothing.
# Box head: the dense centre head (heat map + size + offset, focal loss on every search cell),
# whose peak is also the presence confidence; from scratch it learns several times faster than
# STARK's corner head (docs/models.md, "Why the fast family uses the centre head"). TIR input:
# radiometric (°C in a fixed 0-50 °C window, from the base config): absolute temperature is the
# strongest cue there is (train IoU 0.42 vs 0.17 for per-crop min-max after 2 epochs of phase 1).
# 8-bit AGC video carries no temperatures; it is read per crop (tir_agc_mode), a mode phase 2
# trains on 30 % of its samples, so the shipped models also run on AGC cameras (RGBT234).
# Figures in docs/models.md (benchmarks/model_speed.py).
_base_: tird_r50.yaml
model:
  name: tird_fast
  template_size: 64
  search_size: 160
  template_factor: 2.0
  search_factor: 4.0
  backbone: {name: mobilenet_v3_small, trainable: [all], frozen_bn: false}
  # no dropout: from scratch on a small budget the model underfits (and dropout cost 8 % of a step)
  transformer: {d_model: 128, nhead: 4, enc_layers: 2, dec_layers: 2, dim_feedforward: 512,
                dropout: 0.0}
  head: {type: center, channels: 128, score_head: false, merge: sum}
  encoding: {tir_agc_mode: per_crop}

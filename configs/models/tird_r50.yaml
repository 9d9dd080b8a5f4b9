# The paper's TIR-D tracker (§IV): TIR and depth streams, each adaptation layer (3x3 conv, ReLU,
# 1x1 conv, hidden 16) → ResNet-50 to layer3 → 1x1 projection; tokens [z_T, z_D, x_T, x_D] with
# modality embeddings; fusion encoder N_fus = 2; STARK's 6-layer decoder; corner head on the summed
# query-weighted search maps; STARK-ST score head. Crops 128/320 as STARK.
_base_: stark_s50.yaml
model:
  name: tird_r50
  modalities: [tir, depth]
  input_layer: adapter
  adapter_hidden: 16
  modality_embed: true
  transformer: {enc_layers: 2}
  head: {score_head: true, merge: sum}
  # Simulator / TLinear raw counts carry a counts → °C calibration; a fixed 0–50 °C window keeps
  # people (~28–34 °C) mid-range and saturates only hot sources. Depth: fixed 0.5–10 m.
  encoding: {tir_mode: celsius, tir_min: 0.0, tir_max: 50.0, depth_min_m: 0.5, depth_max_m: 10.0,
             depth_valid_channel: false}

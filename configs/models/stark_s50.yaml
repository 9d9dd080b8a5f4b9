# Official STARK-S50 (stark.md §1.1): one RGB stream, ResNet-50 to layer3 with frozen BN
# (layer2/layer3 train), hidden 256, 6 + 6 post-norm layers, corner head, 128/320 crops at 2/5.
# These are ModelConfig's defaults, spelled out so the file documents the architecture.
model:
  name: stark_s50
  modalities: [rgb]
  num_templates: 1
  template_size: 128
  search_size: 320
  template_factor: 2.0
  search_factor: 5.0
  backbone: {name: resnet50, trainable: [layer2, layer3], frozen_bn: true}
  transformer: {d_model: 256, nhead: 8, enc_layers: 6, dec_layers: 6, dim_feedforward: 2048,
                dropout: 0.1}
  head: {channels: 256, corner_offset: 0.0, score_head: false, merge: sum}

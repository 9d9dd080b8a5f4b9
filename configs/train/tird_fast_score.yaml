# Score-head stage (STARK-ST stage 2): only the presence head trains, with BCE on positive and
# negative pairs (absent frames / other sequences), from the phase-2 weights:
#   tirdtrack train configs/train/tird_fast_score.yaml --init ckpt:<phase-2 run>/final.pt
_base_: [../models/tird_fast.yaml, base_fast.yaml]
name: tird_fast_score
model:
  # the fast family's box stage has no score head (the heat-map peak is its confidence); this
  # stage adds STARK-ST's MLP head on the decoder output and trains only it
  head: {score_head: true}
data:
  negative_prob: 0.5
train:
  stage: score
  epochs: 5
  lr: 1.0e-4
  warmup_epochs: 0
  checkpoint_every: 1
  val_every: 5

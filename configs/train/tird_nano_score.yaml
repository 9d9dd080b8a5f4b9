# Score-head stage (STARK-ST stage 2) for the shipped TIR-D (issue 17): a presence head (STARK-ST's
# MLP on the decoder output) trained with BCE on positive pairs and negative pairs (the target
# absent: another sequence's or another image's search region), everything else frozen, from the
# shipped phase-2 weights:
#   tirdtrack train configs/train/tird_nano_score.yaml --init ckpt:runs/tird_nano_long-001/final.pt
# Same data and depth dropout as tird_nano_long.yaml, so the head also learns thermal-only frames.
# Measured (docs/tracking.md): it learns nothing on the shipped TIR-D (BCE 0.693 -> 0.679 in two
# epochs, val accuracy 0.52), as the sampler's negatives are other people, whom the frozen features
# do not tell apart; the shipped model keeps the calibrated heat-map peak as its confidence.
_base_: [../models/tird_nano.yaml, base_fast.yaml]
name: tird_nano_score
model:
  optional_modalities: [depth]
  head: {score_head: true}
data:
  train:
    - {path: cache/sim/train, sim_suite: train, weight: 1.0}
    - {path: ../shared/data/hituav_person/train.json, weight: 1.0}
  augment: {tir_agc_prob: 0.5, modality_dropout: {depth: 0.3}}
  negative_prob: 0.5
  num_workers: 0
train:
  stage: score
  epochs: 4
  samples_per_epoch: 2048
  lr: 2.0e-3
  warmup_epochs: 0
  checkpoint_every: 1
  keep_last: 4
  val_every: 2
  num_threads: 1

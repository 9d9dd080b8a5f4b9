# Score-head stage at paper scale (STARK-ST stage 2: 50 epochs of BCE in STARK; shorter here):
#   tirdtrack train configs/train/tird_r50_score.yaml --init ckpt:<tird_r50 run>/final.pt
_base_: [../models/tird_r50.yaml, base_r50.yaml]
name: tird_r50_score
data:
  negative_prob: 0.5
train:
  stage: score
  epochs: 10
  warmup_epochs: 0
  checkpoint_every: 2
  val_every: 2

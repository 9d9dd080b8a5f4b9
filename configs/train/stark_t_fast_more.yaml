# Stage 3, more data: the STARK-T model continued on a 72-sequence train suite (18 before; the
# first 18 of the 72 are those 18). The 18-sequence models overfit it (TIR-D train-pair IoU 0.72
# against val AO 0.66; frozen trunks, k = 0, score higher on val), so more scenes are the lever.
# Every network continued this way gets the same 10 x 2048 pairs (docs/results.md):
#   tirdtrack train configs/train/stark_t_fast_more.yaml --init ckpt:<its 30-epoch run>/final.pt
_base_: stark_t_fast_equal.yaml
name: stark_t_fast_more
data:
  train: [{path: cache/sim/train72, sim_suite: train, sim_sequences: 72}]
train:
  epochs: 10
  lr: 5.0e-4          # half of phase 1/2's peak: the weights are trained, not fresh
  warmup_epochs: 1
  val_every: 10

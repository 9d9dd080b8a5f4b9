# The control of tird_nano_distract.yaml: the same leg (data, schedule, seed, budget) with
# ordinary pairs only, so the difference between the two is the distractor-centred pairs':
#   tirdtrack train configs/train/tird_nano_nodistract.yaml --init ckpt:src/tirdtrack/assets/tird_fast.safetensors
_base_: tird_nano_distract.yaml
name: tird_nano_nodistract
data:
  distractor_prob: 0.0

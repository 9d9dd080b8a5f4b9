# TIR-D on NanoTrack's trunk (real RGB tracking weights, Apache-2.0; models/nanotrack.py): the
# fast family's geometry (64 px template at factor 2, 160 px search at factor 4, hidden 128,
# 2 fusion + 2 decoder layers, centre head) with the d-li14 MobileNetV3-Small cut at stride 16
# (48 channels; `nanotrack_v3` = 96). Both streams start from the NanoTrack trunk
# (`--init nanotrack:PTH`, each adapter as grey replication into NanoTrack's 0-255 range); the
# centre head is narrower than tird_fast's (64 instead of 128 channels), for the one-thread budget.
_base_: tird_fast.yaml
model:
  name: tird_nano
  backbone: {name: nanotrack, trainable: [all], frozen_bn: false}
  head: {type: center, channels: 64, score_head: false, merge: sum}

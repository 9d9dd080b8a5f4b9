# Issue 15's trunk ablation "NanoTrack V2 vs V3": stark_t_simonly.yaml exactly (same data,
# schedule, seed and budget: 3 x 4096 simulated pairs), with NanoTrack V3's trunk (blocks 0-9,
# 96 channels, block 9 at stride 1) and its weights:
#   tirdtrack train configs/train/stark_t_simonly_v3trunk.yaml --init nanotrack:../shared/models/nanotrack/nanotrackv3.pth
# Scored beside stark_t_simonly (V2 trunk) and stark_t_simonly_scratch on real thermal val and
# simulated val (docs/results.md); speed of both trunks in docs/models.md.
_base_: stark_t_simonly.yaml
name: stark_t_simonly_v3trunk
model:
  backbone: {name: nanotrack_v3}

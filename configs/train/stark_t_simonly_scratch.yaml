# Issue 15's ablation "NanoTrack init vs from scratch": stark_t_simonly.yaml exactly (same data,
# schedule, seed and budget: 3 x 4096 simulated pairs), but no --init, so the NanoTrack-shaped
# trunk starts from random weights:
#   tirdtrack train configs/train/stark_t_simonly_scratch.yaml
# Scored on real thermal val by benchmarks/real_thermal.py and on simulated val, beside
# stark_t_simonly (docs/results.md, "Ablations").
_base_: stark_t_simonly.yaml
name: stark_t_simonly_scratch

# STARK-D baseline (depth only), trained with the phase-2 recipe; initialise like TIR-D with
# `--init thermal:<phase-1 run>/final.pt` for the paper's comparison, or omit --init.
_base_: [tird_fast.yaml, ../models/stark_d_fast.yaml]
name: stark_d_fast

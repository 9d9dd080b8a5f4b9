# STARK-D baseline at paper scale (depth only), phase-2 recipe.
_base_: [tird_r50.yaml, ../models/stark_d_r50.yaml]
name: stark_d_r50

# Official STARK-ST50: STARK-S50 + a dynamic template slot + the 3-layer MLP score head.
_base_: stark_s50.yaml
model:
  name: stark_st50
  num_templates: 2
  head: {score_head: true}

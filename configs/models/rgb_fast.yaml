# Single-stream RGB sibling of tird_fast (ImageNet-normalised input, no adapter).
_base_: tird_fast.yaml
model:
  name: rgb_fast
  modalities: [rgb]

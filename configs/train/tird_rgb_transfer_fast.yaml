# Paper Table I "TIR-D (RGB transfer)": the TIR-D model, phase-2 recipe, initialised from the RGB
# phase-1 model instead of the thermal one:
#   tirdtrack train configs/train/tird_rgb_transfer_fast.yaml --init thermal:<rgb_fast run>/final.pt
_base_: tird_fast.yaml
name: tird_rgb_transfer_fast

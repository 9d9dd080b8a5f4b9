# Paper Table I "TIR-D (RGB transfer)" at paper scale: TIR-D initialised from official STARK-S50
# (RGB) weights instead of the thermal phase-1 model:
#   tirdtrack train configs/train/tird_rgb_transfer_r50.yaml --init stark:STARKS_ep0500.pth.tar
_base_: tird_r50.yaml
name: tird_rgb_transfer_r50

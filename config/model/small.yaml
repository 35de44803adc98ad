# The shipped CPU default: the EndoDDC topology with narrow layers (13.6 M parameters).
preset: small
diffusion:
  init: coarse_depth
  grid: native
  sampling_steps: 10

# The shipped CPU default: the EndoDDC topology with narrow layers (about 3 M parameters).
preset: small
diffusion:
  init: coarse_depth
  grid: native
  sampling_steps: 10

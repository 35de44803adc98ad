# The reference code's behaviour, for parity with checkpoints trained by it: diffusion from pure
# noise on the squashed 64x64 grid, batch-wide quantiles.
preset: paper
depth_format: linear
diffusion:
  init: noise
  grid: official
  quantile_scope: batch

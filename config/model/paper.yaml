# The reference EndoDDC architecture (100.5 M parameters; weights compatible with the authors'
# checkpoints after endoddc_convert). Behaviour switches below are the product defaults.
preset: paper
depth_format: linear        # linear | exp  (must match the checkpoint)
gru_iters: 5
use_diffusion: true
seed: 43
diffusion:
  init: coarse_depth        # coarse_depth (the paper) | noise (the reference code)
  grid: native              # native (1/4 res, padded to 8) | official (64x64 round trip)
  condition: hidden         # hidden | none ("w/o Depth Grad" ablation)
  quantile_scope: sample    # sample | batch (the reference)
  sampling_steps: 20

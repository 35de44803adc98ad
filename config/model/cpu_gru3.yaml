# config/model/cpu_prefill.yaml's network with three ConvGRU iterations instead of two: the same
# parameters (every iteration runs the same update block), one more refinement of the depth and its
# gradient per frame, about 6 ms on this CPU. A tuning row of the README, not shipped.
preset: tiny
input_height: 128
input_width: 160
gru_iters: 3
diffusion:
  sampling_steps: 2
  timestep_spacing: trailing
prefill: nearest

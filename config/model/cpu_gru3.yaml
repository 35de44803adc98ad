# config/model/cpu_prefill.yaml's network with three ConvGRU iterations instead of two: the same
# parameters (every iteration runs the same update block), one more refinement of the depth and its
# gradient per frame, about 6 ms on this CPU. Tuning rows of the README, not shipped: stage 6 trained
# three more epochs with it, at the lower rate and at stage 6's,
#   endoddc_train --config config/train/shipped_rgb_dropout_more.yaml --model config/model/cpu_gru3.yaml --out runs/shipped_gru3_low
#   endoddc_train --config config/train/shipped_rgb_dropout_more.yaml --model config/model/cpu_gru3.yaml --lr 1.5e-4 --out runs/shipped_gru3
preset: tiny
input_height: 128
input_width: 160
gru_iters: 3
diffusion:
  sampling_steps: 2
  timestep_spacing: trailing
prefill: nearest

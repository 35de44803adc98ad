# The shipped file's stored options (models/endoddc_cpu.safetensors): config/model/cpu_linear.yaml's
# network (config/model/cpu_prefill.yaml's with the linear pre-fill, the one stage 13 was trained
# with), run with three ConvGRU iterations (the same update block once more, no new parameters)
# and one trailing DDIM step instead of two and two; chosen on the tuning split (README "Sensors
# and densities"). Stored with the weights (stage 13: README "Training") by
#   endoddc_convert --input runs/stage13_mean/model.safetensors \
#                   --output models/endoddc_cpu.safetensors --model-options config/model/cpu_shipped.yaml
preset: tiny
input_height: 128
input_width: 160
gru_iters: 3
diffusion:
  sampling_steps: 1
  timestep_spacing: trailing
prefill: linear

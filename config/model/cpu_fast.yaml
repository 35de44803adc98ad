# The shipped CPU model (models/endoddc_cpu.safetensors): config/model/cpu.yaml's network with a
# 2-step diffusion, trailing timesteps 999 and 499 instead of the 4 leading ones (750, 500, 250,
# 0). The sampler is part of the trained graph (the depth loss reaches the UNet through it), so a
# schedule is fine-tuned for, not switched at inference: config/train/shipped_fast.yaml.
preset: tiny
input_height: 128
input_width: 160
diffusion:
  sampling_steps: 2
  timestep_spacing: trailing

# The shipped CPU model's network from stage 4 to stage 12 (models/endoddc_cpu.safetensors; stage 13
# moved to config/model/cpu_linear.yaml): config/model/cpu_fast.yaml's network and 2-step trailing
# diffusion, with the nearest pre-fill (model/prefill.h): the backbone's depth stem sees nearest
# fill of the sparse map instead of the map itself, so every pixel of its depth input carries a
# measured-depth estimate however few the samples are. Fine-tuned from the sparse-map model by
# config/train/shipped_prefill.yaml, shipped_prefill_more.yaml and shipped_rgb_dropout.yaml.
preset: tiny
input_height: 128
input_width: 160
diffusion:
  sampling_steps: 2
  timestep_spacing: trailing
prefill: nearest

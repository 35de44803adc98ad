# An ablation row of README "Sensors and densities", not the shipped model: config/model/cpu_prefill.yaml's
# network with the linear pre-fill (model/prefill.h): the backbone's depth stem sees the sparse map
# interpolated over its samples' Delaunay triangles (nearest fill outside their hull). Fine-tuned
# from the shipped model by config/train/shipped_linear.yaml.
preset: tiny
input_height: 128
input_width: 160
diffusion:
  sampling_steps: 2
  timestep_spacing: trailing
prefill: linear

# config/model/cpu_prefill.yaml's network with the linear pre-fill (model/prefill.h): the backbone's
# depth stem sees the sparse map interpolated over its samples' Delaunay triangles (nearest fill
# outside their hull). Stage 13 of the shipped model was trained with it
# (config/train/stage12_linear_seed65.yaml and _seed66.yaml; README "Training"); an earlier ablation
# row fine-tuned stage 5 with it (config/train/shipped_linear.yaml).
preset: tiny
input_height: 128
input_width: 160
diffusion:
  sampling_steps: 2
  timestep_spacing: trailing
prefill: linear

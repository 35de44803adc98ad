# The fifth stage of the shipped default model (models/endoddc_cpu.safetensors): the fourth stage
# (config/train/shipped_prefill.yaml) trained two more epochs on other scenes and sensor draws
# (seed 46), 1500 steps of 2 images; the sixth and last (shipped_rgb_dropout.yaml) starts from its
# model_last.safetensors.
#   endoddc_train --config config/train/shipped_prefill_more.yaml --out runs/shipped_prefill_more
data:
  format: synthetic
  points: 500
  sensor_range: true
  sensors:
    min_points: 30
    max_points: 60000
    uniform_weight: 0.4
    grid_weight: 0.2
    spots_weight: 0.2
    stereo_weight: 0.2
    noise_probability: 0.5
    max_noise_sigma_mm: 0.2
    max_noise_relative: 0.01
    max_outlier_fraction: 0.01
  frames: 1500
  val_frames: 20
  seed: 46
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
model: config/model/cpu_prefill.yaml
init_weights: runs/shipped_prefill/model_last.safetensors
optimizer:
  lr: 2.5e-4
  weight_decay: 0.01
schedule:
  warmup_epochs: 0
  milestones: []
  gamma: 0.5
epochs: 2
batch_size: 2
checkpoint_every_steps: 250
keep_checkpoints: 2
seed: 46
threads: 1
out_dir: runs/shipped_prefill_more

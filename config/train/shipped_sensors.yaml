# The third stage of the shipped default model (models/endoddc_cpu.safetensors): fine-tunes the
# 2-step model of config/train/shipped_fast.yaml on the range of sensors a robot has. Every
# training sample draws its own sensor (data/sensor_range.h): 30 to 60000 measured pixels per
# 256x320 camera frame, log-uniform (scaled to the 128x160 training frames by count_at_size), a
# uniform, ToF-grid, spot-lattice or stereo-like pattern, and on half the samples depth noise and
# up to 1 % outliers. Validation stays at 500 uniform points so the epochs compare with the earlier
# stages. The pipeline's sample correction (pipeline/sample_correction.h) does the rest at the
# camera's resolution.
#   endoddc_train --config config/train/shipped_sensors.yaml --out runs/shipped_sensors
# 2250 steps of 2 images at a constant learning rate; its model_last.safetensors is the shipped
# file (validation at 500 uniform points is kept for the record, not for choosing the epoch).
# (init_weights is the 2-step model as it was before this stage replaced it: git show
# b0eb7ef:models/endoddc_cpu.safetensors.)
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
  seed: 45
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
model: config/model/cpu_fast.yaml
init_weights: models/endoddc_cpu.safetensors
optimizer:
  lr: 2.5e-4
  weight_decay: 0.01
schedule:
  warmup_epochs: 0
  milestones: []
  gamma: 0.5
epochs: 3
batch_size: 2
checkpoint_every_steps: 250
keep_checkpoints: 2
seed: 45
threads: 1
out_dir: runs/shipped_sensors

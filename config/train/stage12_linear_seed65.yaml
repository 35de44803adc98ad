# A stage-13 run (README "Training"; "Sensors and densities", rows 14): stage 12's weights (the
# three-way mean, runs/stage12_mean) trained 3 more epochs with its one-frame-per-scene recipe
# (stage11_one_frame_seed59.yaml), the network's pre-fill linear (config/model/cpu_linear.yaml)
# instead of nearest and nothing else changed (seed 65; stage12_linear_seed66.yaml is its other
# seed).
#   endoddc_train --config config/train/stage12_linear_seed65.yaml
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
  frames_per_scene: 1
  val_frames: 20
  seed: 65
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
  rgb_dropout: 0.15
  relight: 0.5
model: config/model/cpu_linear.yaml
init_weights: runs/stage12_mean/model.safetensors
optimizer:
  lr: 6.0e-5
  weight_decay: 0.01
schedule:
  warmup_epochs: 0
  milestones: [1, 2]
  gamma: 0.4
epochs: 3
batch_size: 2
checkpoint_every_steps: 250
keep_checkpoints: 2
seed: 65
threads: 1
loss:
  deployed: 2.0
out_dir: runs/stage12_linear_seed65

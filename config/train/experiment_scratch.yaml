# Experiment (not a shipped stage): the shipped design trained from scratch in one run, with the
# sensor range, the nearest pre-fill and the depth-only samples (data.rgb_dropout) from the first
# step, instead of the six stages of models/endoddc_cpu.safetensors (README "Sensors and
# densities", "Not done yet"). 9000 steps of 2 images; checkpoints every 250, so an interrupted
# run continues with --resume.
#   endoddc_train --config config/train/experiment_scratch.yaml [--resume]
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
  frames_per_scene: 5
  val_frames: 20
  seed: 50
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
  rgb_dropout: 0.3
model: config/model/cpu_prefill.yaml
optimizer:
  lr: 1.0e-3
  weight_decay: 0.01
schedule:
  warmup_epochs: 1
  milestones: [6, 9, 11]
  gamma: 0.5
epochs: 12
batch_size: 2
checkpoint_every_steps: 250
keep_checkpoints: 2
seed: 50
threads: 2
out_dir: runs/scratch_rgb_dropout

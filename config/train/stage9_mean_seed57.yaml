# The eleventh stage of the shipped default model: the tenth stage (the mean of
# stage9_seed55.yaml's and stage9_seed56.yaml's weights, runs/stage9_mean/model.safetensors) trained
# 3 more epochs with the same recipe on other scenes (seed 57). Chosen on the tuning split (README
# "Sensors and densities", rows 10). The twelfth and last stage, the shipped file
# (models/endoddc_cpu.safetensors), is the element-wise mean of its model_last.safetensors and the
# two runs from it of stage11_one_frame_seed59.yaml and _seed60.yaml (README "Training").
# stage9_mean_seed58.yaml is the same from the same weights on other scenes again, a tuning row.
#   endoddc_train --config config/train/stage9_mean_seed57.yaml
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
  seed: 57
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
  rgb_dropout: 0.15
  relight: 0.5
model: config/model/cpu_prefill.yaml
init_weights: runs/stage9_mean/model.safetensors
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
seed: 57
threads: 1
loss:
  deployed: 2.0
out_dir: runs/stage9_mean_seed57

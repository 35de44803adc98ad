# The ninth stage of the shipped default model (README "Training"): the mean of
# shipped_continued_seed51.yaml's and _seed52.yaml's weights (stage 8), written by
#   endoddc_convert --input runs/shipped_continued_seed51/model_last.safetensors \
#       --average runs/shipped_continued_seed52/model_last.safetensors --output runs/shipped_continued_mean/model.safetensors
# trained 3 more epochs with the same recipe on other scenes (seed 53). The two runs of the tenth
# stage (stage9_seed55.yaml, stage9_seed56.yaml) start from its model_last.safetensors.
#   endoddc_train --config config/train/shipped_continued_mean_seed53.yaml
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
  seed: 53
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
  rgb_dropout: 0.15
  relight: 0.5
model: config/model/cpu_prefill.yaml
init_weights: runs/shipped_continued_mean/model.safetensors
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
seed: 53
threads: 1
loss:
  deployed: 2.0
out_dir: runs/shipped_continued_mean_seed53

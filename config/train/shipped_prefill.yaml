# The fourth stage of the shipped default model (models/endoddc_cpu.safetensors): the third stage's
# sensor-range model (config/train/shipped_sensors.yaml) fine-tuned with the nearest pre-fill
# (config/model/cpu_prefill.yaml) on the same range of sensors: one epoch, 750 steps of 2 images.
#   endoddc_train --config config/train/shipped_prefill.yaml --out runs/shipped_prefill
# (init_weights is the third stage's model as it was before the pre-fill stages replaced it:
# git show caaba40:models/endoddc_cpu.safetensors.) The fifth stage continues from its
# model_last.safetensors: config/train/shipped_prefill_more.yaml.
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
model: config/model/cpu_prefill.yaml
init_weights: models/endoddc_cpu.safetensors
optimizer:
  lr: 2.5e-4
  weight_decay: 0.01
schedule:
  warmup_epochs: 0
  milestones: []
  gamma: 0.5
epochs: 1
batch_size: 2
checkpoint_every_steps: 250
keep_checkpoints: 2
seed: 45
threads: 1
out_dir: runs/shipped_prefill

# The sixth stage of the shipped default model (models/endoddc_cpu.safetensors): the fifth
# stage (shipped_prefill_more.yaml) fine-tuned 3 epochs on more varied scenes (300 scenes of 5 frames
# per epoch instead of 60 of 25), every sample across the sensor range, a decaying rate, and 30 % of
# the samples with their RGB flattened to its mean colour (data.rgb_dropout), so that the network
# completes them from the depth alone; the seventh stage (shipped_relight_deployed_fewer_flat.yaml)
# continues from its model_last.safetensors.
#   endoddc_train --config config/train/shipped_rgb_dropout.yaml --out runs/shipped_rgb_dropout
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
  seed: 48
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
  rgb_dropout: 0.3
model: config/model/cpu_prefill.yaml
init_weights: runs/shipped_prefill_more/model_last.safetensors
optimizer:
  lr: 1.5e-4
  weight_decay: 0.01
schedule:
  warmup_epochs: 0
  milestones: [1, 2]
  gamma: 0.4
epochs: 3
batch_size: 2
checkpoint_every_steps: 250
keep_checkpoints: 2
seed: 48
threads: 1
out_dir: runs/shipped_rgb_dropout

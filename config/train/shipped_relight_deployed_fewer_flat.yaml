# The seventh stage of the shipped default model (models/endoddc_cpu.safetensors): the
# sixth stage (shipped_rgb_dropout.yaml) trained 3 more epochs on other scenes (seed 49) at the
# lower rate, with half the samples relit (data.relight, data/relighting.h: exposure, gamma, tissue
# colour and a smooth gain field beyond the renderer's ranges), the loss on the depth the pipeline
# publishes (loss.deployed: 2, train/deployed_depth.h) and 15 % of the samples depth-only
# (data.rgb_dropout, half of stage 6's: the relit samples keep the image from tying the network to
# the renderer's light). Chosen on the tuning split (README "Sensors and densities", rows 8); the
# eighth stage (shipped_continued.yaml) continues from its model_last.safetensors.
#   endoddc_train --config config/train/shipped_relight_deployed_fewer_flat.yaml
# (init_weights is the sixth stage's output; the same weights are in the file it was shipped as:
# git show cf850f4:models/endoddc_cpu.safetensors.)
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
  seed: 49
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
  rgb_dropout: 0.15
  relight: 0.5
model: config/model/cpu_prefill.yaml
init_weights: runs/shipped_rgb_dropout/model_last.safetensors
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
seed: 49
threads: 1
loss:
  deployed: 2.0
out_dir: runs/shipped_relight_deployed_fewer_flat

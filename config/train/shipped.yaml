# The first stage of the shipped default model (models/endoddc_cpu.safetensors; the second stage,
# config/train/shipped_fast.yaml, fine-tunes it for a 2-step diffusion), on a 2-core CPU in about
# 40 minutes:
#   endoddc_train --config config/train/shipped.yaml --out runs/shipped
# Randomized synthetic colon scenes (lights, exposure, tissue, wall shape; synthetic/scene_randomization.h)
# so the model does not learn one renderer setting. 60 scenes of 25 frames each epoch, fresh sparse
# points and augmentation every epoch, rendered at the network size of config/model/cpu.yaml.
data:
  format: synthetic
  points: 500
  frames: 1500
  val_frames: 20
  seed: 43
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
model: config/model/cpu.yaml
optimizer:
  lr: 1.0e-3
  weight_decay: 0.01
schedule:
  warmup_epochs: 1
  milestones: [2, 3]
  gamma: 0.5
epochs: 4
batch_size: 2
checkpoint_every_steps: 300
keep_checkpoints: 2
seed: 43
threads: 2
out_dir: runs/shipped

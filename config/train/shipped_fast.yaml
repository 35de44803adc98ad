# The second stage of the shipped default model: fine-tunes the first stage (config/train/shipped.yaml,
# a 4-step diffusion) for a 2-step one (config/model/cpu_fast.yaml), one epoch of randomized data at
# a quarter of its learning rate, 12 minutes on a 2-core CPU. Its model_best.safetensors is
# models/endoddc_cpu.safetensors:
#   endoddc_train --config config/train/shipped.yaml --out runs/shipped
#   endoddc_train --config config/train/shipped_fast.yaml --out runs/shipped_fast   # init_weights below
# (init_weights names the first stage's output as it was committed before this stage replaced it.)
data:
  format: synthetic
  points: 500
  frames: 1500
  val_frames: 20
  seed: 44
  workers: 0
  height: 128
  width: 160
  randomize: true
  augment: true
model: config/model/cpu_fast.yaml
init_weights: runs/shipped/model_best.safetensors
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
seed: 44
threads: 2
out_dir: runs/shipped_fast

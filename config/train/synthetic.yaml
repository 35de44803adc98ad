# A small training run on procedurally generated colon scenes (no dataset needed):
#   endoddc_train --config config/train/synthetic.yaml
# Keys absent here keep their defaults (include/endoddc/train/train_options.h: the EndoDDC
# training script's values); unknown keys are errors.
data:
  format: synthetic     # synthetic | c3vd | h5
  points: 500           # sparse points per sample (uniform over valid ground truth)
  frames: 200           # training frames per epoch
  val_frames: 20        # validation frames, drawn from other seeds
  seed: 43
  workers: 0
model: small            # a preset (paper, small, tiny) or a model YAML, e.g. config/model/small.yaml
optimizer:
  lr: 5.0e-4            # lr0 (the script's value; the paper and config default use 1e-3)
  weight_decay: 0.01
  betas: [0.9, 0.999]
  eps: 1.0e-8
schedule:
  warmup_epochs: 1      # linear warm-up: lr0 * n / (iters_per_epoch + 1) in epoch 1
  milestones: [4, 6]    # x gamma after these epochs (the reference: [18, 24, 28, 32, 36] of 36)
  gamma: 0.5
epochs: 8
batch_size: 2           # per process; the loss is divided by it
max_steps: 0            # 0 = no limit
loss:                   # SeqL1 + SeqL2 + 10 SeqGradL1 + 10 Noise
  l1: 1
  l2: 1
  grad: 10
  noise: 10
  deployed: 0           # L1 + L2 of the depth the pipeline publishes (train/deployed_depth.h); 0 = off
  max_depth_mm: 100
  gamma: 0.9            # weight of iteration k of N: gamma^(N-1-k)
checkpoint_every_steps: 100
keep_checkpoints: 3
max_consecutive_nonfinite: 5
seed: 43
device: cpu
threads: 2
out_dir: runs/synthetic

# The network of the shipped CPU default (models/endoddc_cpu.safetensors; its first training stage,
# config/train/shipped.yaml, with the tiny preset's 4-step diffusion; the second stage,
# config/model/cpu_fast.yaml, cuts that to 2 steps): the tiny preset's narrow layers at half the
# camera resolution. At 128x160 the 500 sparse points of a 256x320 frame are 2.4 % of the
# network's pixels instead of 0.6 %, which a small network learns to complete in a CPU-sized
# training budget; the pipeline resizes frames to this size and maps the depth back.
preset: tiny
input_height: 128
input_width: 160

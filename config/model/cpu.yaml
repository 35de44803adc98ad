# The shipped CPU default (models/endoddc_cpu.safetensors): the tiny preset's narrow layers at half
# the camera resolution. At 128x160 the 500 sparse points of a 256x320 frame are 2.4 % of the
# network's pixels instead of 0.6 %, which a small network learns to complete in a CPU-sized
# training budget; the pipeline resizes frames to this size and maps the depth back.
preset: tiny
input_height: 128
input_width: 160

# The nodelet on a GPU: the shipped model in bf16 autocast, replayed as a CUDA graph for the
# network size. Keys not given keep config/endoddc.yaml's defaults (see there).
#   roslaunch endoddc endoddc.launch config:=$(rospack find endoddc)/config/endoddc_gpu.yaml
# With pipeline.allow_cpu_fallback a machine without a usable GPU runs fp32 on the CPU instead.
pipeline:
  device: cuda
  precision: bf16      # mixed precision; quantiles, normalisation, softmax, timestep embedding and DySPN stay fp32
  threads: 2           # host threads for the pre- and post-processing
  cuda_graphs: true
  cudnn_benchmark: true
  stage_timing: false  # the network is one graph replay: there are no stages to time
  sample_correction:   # after the network, at the camera's resolution: the depth follows the samples
    enabled: true      # (pipeline/sample_correction.h; README "Sensors and densities")
    outlier_mm: 3.0    # a sample whose residual disagrees with its neighbours' by more than
    outlier_relative: 0.1  # max(3 mm, 10 % of its depth, 8 x the frame's median disagreement)
    outlier_spread: 8.0    # is an outlier and ignored
  self_check:
    enabled: true

# The nodelet's configuration (include/endoddc_ros/nodelet_options.h; unknown keys are errors).
# launch/endoddc.launch loads this file; its args `weights` and `device` override the pipeline's.
pipeline:
  weights: ""          # a safetensors file from endoddc_train; "" with no model = the shipped model
  device: cpu          # cpu | cuda | cuda:N
  precision: fp32      # fp32 | bf16 | fp16 (fp16 needs CUDA)
  threads: 2           # intra-op threads
  fit: crop            # crop | pad: how a frame of another aspect ratio meets the network size
  min_depth_mm: 0.5
  max_depth_mm: 150
  sample_correction:   # after the network, at the camera's resolution: the depth follows the samples
    enabled: true      # (pipeline/sample_correction.h; README "Sensors and densities")
    outlier_mm: 3.0    # a sample whose residual disagrees with its neighbours' by more than
    outlier_relative: 0.1  # max(3 mm, 10 % of its depth, 8 x the frame's median disagreement)
    outlier_spread: 8.0    # is an outlier and ignored
    interpolation: linear  # linear (over the samples' triangles) | gaussian: how residuals spread
    spacing_factor: 0.5    # the gaussian's finest scale in mean sample spacings
  fine_detail:         # last: where the samples' triangles are small, their linear interpolation
    enabled: true      # (pipeline/fine_detail.h): weight 1 / (1 + (L / (scale x a network pixel))^4),
    scale: 6.0         # L the longest edge of the pixel's triangle
    beyond_hull: true  # past the samples' hull: toward the nearest sample, L twice the distance to it,
    beyond_hull_scale: 20.0  # with a crossover of its own (the network's extrapolation is the first
                             # thing to fail on scenes unlike its training data)
  self_check:          # hold out a tenth of the sparse points and compare with nearest fill there
    enabled: true
    holdout_fraction: 0.1
    fallback: none     # none | nearest: publish nearest fill when the network is worse
    warn_after_frames: 5
  sampling:            # the diffusion's DDIM schedule; model = the one the weights were trained with.
    preset: model      # Others (reference, or steps / spacing / start_step) cost accuracy: README,
                       # "The diffusion schedule". Also a dynamic_reconfigure knob.
  # GPU speed (README, "Performance"; config/endoddc_gpu.yaml turns them on):
  cuda_graphs: false   # replay the network as one CUDA graph (CUDA only; the first frame captures it)
  cudnn_benchmark: true  # cuDNN picks its fastest algorithms per shape (CUDA only, process-wide)
  channels_last: []    # stages in NHWC memory format: backbone, gru, diffusion, spn
  stage_timing: true   # per-stage times in ~stats (on a GPU by CUDA events: no synchronisation)
  allow_cpu_fallback: false  # device cuda without a usable GPU: run fp32 on the CPU (warning) instead of failing
sparse_input: image    # image (sparse_depth/image_rect) | points (sparse_points, any frame, via tf2)
sync:
  exact: false         # ExactTime instead of ApproximateTime
  queue_size: 5
  max_stamp_skew_s: 0.05
output:                # runtime-safe: also through dynamic_reconfigure
  depth_mm: false      # also dense_depth/image_rect_mm (16UC1)
  cloud: true
  cloud_stride: 2
  cloud_organized: false
  clip_min_m: 0.0
  clip_max_m: 0.25
diagnostics:
  warn_latency_ms: 2000
  warn_drop_ratio: 0.5
  warn_residual_mm: 2.0
  stale_after_s: 5.0

# Per-frame statistics of the depth-completion nodelet (published on ~stats with every output).
std_msgs/Header header        # the frame's (colour image's) header
string device                 # inference device, e.g. "cpu" or "cuda:0"
string model                  # the loaded model (shipped, a weights file name, or a preset)
uint32 sparse_points          # valid sparse-depth samples in the input frame
uint32 sparse_points_used     # of them given to the network (the rest held out by the self-check)
float32 sparse_residual_median_m  # median |dense - sparse| at the samples the network was given
float32 sparse_residual_p90_m
float32 latency_total_ms      # callback to publish (queue wait included)
float32 latency_pipeline_ms   # CompletionPipeline::complete
float32 latency_preprocess_ms
float32 latency_backbone_ms
float32 latency_gru_ms
float32 latency_diffusion_ms
float32 latency_upsample_ms
float32 latency_spn_ms
float32 latency_postprocess_ms
uint64 frames_received        # synchronised frames that reached the callback
uint64 frames_processed       # completed and published
uint64 frames_dropped         # replaced by a newer frame before the worker took them
uint64 frames_rejected        # failed validation (encoding, size, stamps, TF, no samples)
bool self_check_ran           # the self-check judged this frame
uint32 self_check_held_out    # sparse samples held out for it
float32 self_check_model_mae_m    # the network's error at the held-out samples
float32 self_check_nearest_mae_m  # nearest fill's error there
bool self_check_model_worse   # the network was worse than nearest fill on this frame
uint32 self_check_worse_in_a_row
bool fallback_used            # the published depth is the fallback's (nearest fill)

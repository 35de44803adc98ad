# Per-frame statistics of the depth-completion nodelet.
std_msgs/Header header
string device                 # inference device, e.g. "cpu" or "cuda:0"
string model_preset           # architecture preset of the loaded weights
uint32 sparse_points          # valid sparse-depth samples in the input frame
float32 sparse_residual_m     # mean |dense - sparse| at the sparse samples, metres
float32 latency_total_ms      # callback-to-publish latency
float32 latency_backbone_ms
float32 latency_gru_ms
float32 latency_diffusion_ms
float32 latency_upsample_ms
float32 latency_spn_ms
uint64 frames_processed
uint64 frames_dropped         # frames replaced by a newer one before inference, or rejected

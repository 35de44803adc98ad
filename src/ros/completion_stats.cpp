#include "endoddc_ros/completion_stats.h"

namespace endoddc_ros {

endoddc::CompletionStats make_completion_stats(const endoddc::pipeline::CompletionResult& r,
                                               const std_msgs::Header& header, const std::string& device,
                                               const std::string& model, double total_latency_ms,
                                               const FrameCounters& counters, int64_t worse_in_a_row) {
  using endoddc::pipeline::PipelineStage;
  endoddc::CompletionStats s;
  s.header = header;
  s.device = device;
  s.model = model;
  s.sparse_points = static_cast<uint32_t>(r.sparse_count);
  s.sparse_points_used = static_cast<uint32_t>(r.sparse_used);
  s.sparse_residual_median_m = static_cast<float>(r.residual.median_abs_mm / 1000.0);
  s.sparse_residual_p90_m = static_cast<float>(r.residual.p90_abs_mm / 1000.0);
  s.latency_total_ms = static_cast<float>(total_latency_ms);
  s.latency_pipeline_ms = static_cast<float>(r.timings.total_ms);
  s.latency_preprocess_ms = static_cast<float>(r.timings.ms(PipelineStage::kPreprocess));
  s.latency_backbone_ms = static_cast<float>(r.timings.ms(PipelineStage::kBackbone));
  s.latency_gru_ms = static_cast<float>(r.timings.ms(PipelineStage::kGru));
  s.latency_diffusion_ms = static_cast<float>(r.timings.ms(PipelineStage::kDiffusion));
  s.latency_upsample_ms = static_cast<float>(r.timings.ms(PipelineStage::kUpsample));
  s.latency_spn_ms = static_cast<float>(r.timings.ms(PipelineStage::kSpn));
  s.latency_postprocess_ms = static_cast<float>(r.timings.ms(PipelineStage::kPostprocess));
  s.frames_received = counters.received;
  s.frames_processed = counters.processed;
  s.frames_dropped = counters.dropped;
  s.frames_rejected = counters.rejected;
  s.self_check_ran = r.self_check.checked;
  s.self_check_held_out = static_cast<uint32_t>(r.self_check.held_out);
  s.self_check_model_mae_m = static_cast<float>(r.self_check.model_mae_mm / 1000.0);
  s.self_check_nearest_mae_m = static_cast<float>(r.self_check.nearest_mae_mm / 1000.0);
  s.self_check_model_worse = r.self_check.model_worse;
  s.self_check_worse_in_a_row = static_cast<uint32_t>(worse_in_a_row);
  s.fallback_used = r.self_check.fallback_used;
  return s;
}

}  // namespace endoddc_ros

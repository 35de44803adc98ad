// The ~stats message of one completed frame.
#pragma once

#include <cstdint>
#include <string>

#include <endoddc/CompletionStats.h>

#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc_ros {

/// Frame counters of the nodelet since it started.
struct FrameCounters {
  uint64_t received = 0;
  uint64_t processed = 0;
  uint64_t dropped = 0;
  uint64_t rejected = 0;
};

endoddc::CompletionStats make_completion_stats(const endoddc::pipeline::CompletionResult& result,
                                               const std_msgs::Header& header, const std::string& device,
                                               const std::string& model, double total_latency_ms,
                                               const FrameCounters& counters, int64_t worse_in_a_row);

}  // namespace endoddc_ros

// endoddc_evaluate_bag: endoddc_evaluate on rosbags. The frames come from a BagFrameSource (the
// nodelet's conversions), everything else is endoddc_evaluate's: the same flags, Evaluator, CSV,
// summary.json and plots. By default the bag's own sparse depth is completed (--points 0).
#pragma once

#include <optional>
#include <ostream>

#include "endoddc_ros/bag_frame_source.h"
#include "evaluate/evaluate_tool.h"

namespace endoddc_ros {

struct EvaluateBagConfig {
  endoddc::tools::EvaluateConfig evaluation;  ///< --points defaults to 0 here (the bag's sparse depth)
  BagSourceOptions source;
};

/// Parses the command line (see parse_evaluate_args for the exit-code convention).
std::optional<EvaluateBagConfig> parse_evaluate_bag_args(int argc, const char* const* argv, std::ostream& out,
                                                         std::ostream& err, int& exit_code);

/// Evaluates the bags; prints the summary and the frames skipped for want of a partner message.
/// Throws what the pieces throw (eval::EvalError when nothing was evaluated).
endoddc::eval::SweepResult run_evaluate_bag(const EvaluateBagConfig& config, std::ostream& out, std::ostream& err);

/// The whole tool. Returns the exit status.
int evaluate_bag_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace endoddc_ros

// The logic of endoddc_train: a YAML config with command-line overrides, then the Trainer.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "endoddc/train/train_options.h"

namespace endoddc::tools {

/// Command-line values that override the config file (unset = the file's value).
struct TrainOverrides {
  std::optional<std::string> out_dir, model, device, precision, init_weights, init_prefix;
  std::optional<int64_t> max_steps, epochs, batch_size, threads, workers, frames, val_frames, points;
  std::optional<double> lr;
  std::optional<uint64_t> seed;
};

/// The config file with the overrides applied, validated (io::ConfigError otherwise).
train::TrainOptions resolve_train_options(const std::string& config_path, const TrainOverrides& overrides);

/// Trains (resuming from out_dir/checkpoints when `resume`) in this process, which is one rank of a
/// torchrun job when its environment says so. Returns the exit status; throws on failure.
int run_training(const train::TrainOptions& options, bool resume, bool progress_bar);

/// Turns RUN_DIR/train_log.csv into RUN_DIR/loss_curves.png (every loss term over the steps, log
/// scale) and RUN_DIR/val_log.csv, when present, into RUN_DIR/validation.png (RMSE of the model and
/// of nearest fill per epoch). Returns the files written; throws eval::EvalError for a missing log.
std::vector<std::string> plot_training(const std::string& run_dir);

}  // namespace endoddc::tools

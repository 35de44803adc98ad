// The training loop of endoddc_train (DESIGN.md §7, NETWORK.md §11): one process or one rank of a
// torchrun data-parallel job.
//
// Every step: the batch of this rank's shard of the epoch order, forward_train with a per-step
// diffusion seed (derived from the run seed, the step and the rank, so a resumed run draws the
// same noise), SeqL1 + SeqL2 + w·SeqGradL1 + w·Noise divided by the batch size, backward, gradients
// averaged over the ranks, the reference learning rate (warm-up, MultiStep), AdamW. A step whose
// loss or gradients are not finite on any rank is skipped on every rank and counted;
// max_consecutive_nonfinite in a row stop the run with TrainingError before anything non-finite is
// written. Rank 0 alone writes: train_log.csv (every step), checkpoints/ (atomic, resumable),
// val/epoch_NNN/ (the Evaluator's summary, CSV and panels, through CompletionPipeline),
// val_log.csv, model_best.safetensors (best validation RMSE) and model_last.safetensors.
#pragma once

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include <torch/torch.h>

#include "endoddc/train/distributed.h"
#include "endoddc/train/train_options.h"

namespace endoddc::train {

/// A run that cannot go on (repeated non-finite losses, no data, an unusable initialisation).
class TrainingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The figures of one optimizer step (one train_log.csv row).
struct StepRecord {
  int64_t step = 0;  ///< 1-based, over the whole run
  int64_t epoch = 0;
  double lr = 0.0;
  double l1 = 0.0, l2 = 0.0, grad = 0.0, noise = 0.0, deployed = 0.0, total = 0.0;  ///< weighted, / batch size
  bool skipped = false;          ///< non-finite: no update
  double images_per_s = 0.0;     ///< this step, all ranks
  double elapsed_s = 0.0;        ///< since the run (or its resumption) started
};

struct TrainResult {
  int64_t steps = 0;           ///< optimizer steps completed in the whole run
  int64_t epochs_completed = 0;
  int64_t skipped_steps = 0;   ///< in this process's run (since it started or resumed)
  double best_val_rmse_mm = 0.0;  ///< infinity without validation
  std::string last_checkpoint;
  bool resumed = false;
};

/// Test and tool hooks.
struct TrainerHooks {
  std::function<void(const StepRecord&)> on_step;
  /// Replaces the step's total loss before backward (tests inject non-finite losses).
  std::function<torch::Tensor(int64_t step, const torch::Tensor& total)> loss_override;
  /// Replaces the step's normalised RGB input before the forward (tests poison one rank's
  /// activations, so that BatchNorm's running statistics see them).
  std::function<torch::Tensor(int64_t step, const torch::Tensor& rgb)> input_override;
  /// Called on every rank after the gradients of a step are averaged, before the optimizer uses them.
  std::function<void(int64_t step, torch::nn::Module&)> after_gradients;
  /// Called on every rank with the trained model when run() ends.
  std::function<void(torch::nn::Module&)> on_finish;
  bool progress_bar = true;  ///< rank 0 draws a progress line on stderr
};

class Trainer {
 public:
  /// Validates the options and prepares the model, optimiser and data (throws io::ConfigError,
  /// data::DataError, TrainingError). `resume`: continue from the newest good checkpoint of
  /// out_dir/checkpoints (none there: a fresh start, said on stderr).
  Trainer(TrainOptions options, bool resume, DistributedContext context = {}, TrainerHooks hooks = {});
  ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  TrainResult run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The parameters of `model` whose names start with `prefix` ("" = all) take the same-named tensors of
/// a safetensors file (shapes must match). Throws TrainingError naming missing or mis-shaped tensors.
/// Returns how many were loaded.
int64_t initialise_from_weights(torch::nn::Module& model, const std::string& path, const std::string& prefix);

}  // namespace endoddc::train

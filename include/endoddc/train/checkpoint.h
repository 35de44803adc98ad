// Resumable training checkpoints: one safetensors file per checkpoint, written atomically.
//
// A checkpoint holds everything a run needs to continue bit-identically (same parameters after
// N steps + save + load + N steps as after 2N steps in one go, on the CPU with one thread):
//   tensors  `model.<name>`                 every parameter and buffer (io::ordered_state_dict names)
//            `optimizer.<i>.exp_avg`        AdamW state of parameter i (the i-th parameter over all
//            `optimizer.<i>.exp_avg_sq`     param groups, in order); absent for a parameter that has
//            `optimizer.<i>.step`           no state yet (never stepped); int64 scalar
//            `optimizer.<i>.max_exp_avg_sq` only with amsgrad
//            `rng.cpu`                      the CPU generator state (when the state carries one)
//   metadata `format`                       kCheckpointFormat
//            `progress`                     TrainingProgress as JSON
//            `optimizer`                    param-group options (lr, betas, eps, weight_decay, amsgrad)
//                                           and parameter counts, as JSON
//            `train_options`                the run's TrainOptions JSON (as given)
//            `model_options`, `model_training_calls`   when the model is an EndoDdc
//
// Files are `<dir>/step_<8-digit step>.safetensors`. write_safetensors writes a temporary
// `<name>.tmp.XXXXXX` in the same folder, fsyncs it, renames it over the name and fsyncs the
// folder, so a process killed at any point leaves either the previous files or the complete new
// one, plus at most a stale temporary, which the readers here ignore (and can remove).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace endoddc::train {

/// Thrown for a checkpoint that is unreadable, corrupt, of another format, or does not fit the
/// model and optimizer it is loaded into; what() names the file and the problem.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Value of the `format` metadata key.
inline constexpr const char* kCheckpointFormat = "endoddc-train-checkpoint-1";

/// Where a run stands. A checkpoint written after the last step of epoch e stores epoch = e + 1
/// and step_in_epoch = 0.
struct TrainingProgress {
  int64_t epoch = 1;          ///< the epoch in progress, 1-based
  int64_t step_in_epoch = 0;  ///< optimizer steps completed in `epoch` (its position in the epoch's sample order)
  int64_t step = 0;           ///< optimizer steps completed in the whole run
  uint64_t data_seed = 0;     ///< seed of the per-epoch sample orders (order of epoch e = f(data_seed, e))
  int64_t consecutive_nonfinite = 0;  ///< skipped steps in a row with a non-finite loss or gradient
  double best_val_rmse = std::numeric_limits<double>::infinity();  ///< mm; infinity = no validation yet
  int64_t best_epoch = 0;                                          ///< epoch of best_val_rmse; 0 = none
};

/// What a checkpoint saves and restores. `model` and `optimizer` must be set; the optimizer's
/// parameters must be the model's (e.g. AdamW(model->parameters())).
struct TrainingState {
  /// Any module; an EndoDdc (pass `endoddc.ptr()`) also stores its ModelOptions and
  /// training_calls(), which load restores (and checks: other options are a CheckpointError).
  std::shared_ptr<torch::nn::Module> model;
  std::shared_ptr<torch::optim::AdamW> optimizer;
  TrainingProgress progress;
  std::string train_options_json;  ///< stored and restored verbatim (train_options_to_json)
  /// Optional (capture_cpu_rng_state); undefined = not stored. It is one process's generator: in
  /// a distributed run (only rank 0 saves) re-seed the generator per step and rank instead.
  torch::Tensor cpu_rng_state;
};

/// `<dir>/step_<step, 8 digits>.safetensors`.
std::string checkpoint_path(const std::string& dir, int64_t step);

struct CheckpointFile {
  int64_t step = 0;
  std::string path;
};

/// The checkpoint files of `dir` (names `step_<digits>.safetensors` only), oldest step first.
/// An absent folder has none. Temporaries and other files are not listed.
std::vector<CheckpointFile> list_checkpoints(const std::string& dir);

/// Removes the stale temporaries (`*.safetensors.tmp*`) a killed writer left in `dir`; returns
/// their paths. Call it only where no other process is writing checkpoints into `dir`.
std::vector<std::string> remove_stale_temporaries(const std::string& dir);

/// Writes the state to checkpoint_path(dir, state.progress.step) atomically (creating `dir`), then,
/// when keep > 0, deletes the oldest checkpoints of `dir` until `keep` remain (the new one is never
/// deleted). Returns the path. Throws CheckpointError when model or optimizer is missing, and
/// io::TensorFileError when the file cannot be written (the folder keeps its previous files).
std::string save_checkpoint(const std::string& dir, const TrainingState& state, int64_t keep = 0);

/// Restores the state from one checkpoint file into `state`'s existing model and optimizer (the
/// same architecture, the optimizer over the model's parameters in the same order): parameters and
/// buffers are copied in place (the optimizer's references stay valid), the AdamW state of every
/// parameter and the param-group options are replaced, progress, train_options_json and
/// cpu_rng_state are set (cpu_rng_state undefined when the file has none; it is not applied, see
/// restore_cpu_rng_state). Everything is checked before anything changes: on any error `state` is
/// untouched. Throws io::TensorFileError for an unreadable or truncated file, CheckpointError for
/// another format or inconsistent content, io::WeightsError when the model tensors do not match.
void load_checkpoint(const std::string& path, TrainingState& state);

struct ResumedCheckpoint {
  std::string path;
  int64_t step = 0;
  /// Newer checkpoints that could not be loaded, one "path: reason" each (report them).
  std::vector<std::string> skipped;
  /// Stale temporaries that were removed.
  std::vector<std::string> removed_temporaries;
};

/// Loads the newest checkpoint of `dir` that loads (load_checkpoint), falling back to older ones
/// when a newer file is corrupt or truncated. With `remove_temporaries` (rank 0 only in a
/// distributed run) stale temporaries are removed first. Returns nullopt when `dir` holds no
/// checkpoint (state untouched); throws CheckpointError naming every file and its error when
/// checkpoints exist but none loads.
std::optional<ResumedCheckpoint> load_latest_checkpoint(const std::string& dir, TrainingState& state,
                                                        bool remove_temporaries = true);

/// The default CPU generator's state (uint8 CPU tensor): what the model's CPU draws (drop path)
/// continue from.
torch::Tensor capture_cpu_rng_state();
/// Sets the default CPU generator's state; TORCH_CHECK on a tensor that is not such a state.
void restore_cpu_rng_state(const torch::Tensor& state);

}  // namespace endoddc::train

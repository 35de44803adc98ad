// Options of a training run (`endoddc_train --config config/train/NAME.yaml`, DESIGN.md §7).
//
// One schema (io/options_document.h) serves the YAML config and the JSON a checkpoint stores, so a
// resumed run reads back exactly what the first one ran with. Unknown keys are errors. Defaults are
// the EndoDDC training script's values (NETWORK.md §11.5-11.6) where it has one.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "endoddc/data/sensor_range.h"
#include "endoddc/io/config_error.h"
#include "endoddc/train/depth_losses.h"

namespace endoddc::train {

/// Where training samples come from.
enum class DataFormat {
  kSynthetic,  ///< SyntheticColon scenes generated on the fly from `data.seed`
  kC3vd,       ///< a C3VD-style image-pair folder (`data.dir`)
  kH5,         ///< the reference's HDF5 list format (`data.dir` + JSON `data.split`)
};

struct TrainDataOptions {
  DataFormat format = DataFormat::kSynthetic;
  std::string dir;    ///< dataset root (c3vd, h5); unused for synthetic
  std::string split;  ///< the split file (h5: the reference's JSON split, absolute or relative to `dir`)
  int64_t points = 500;      ///< sparse points per sample (the reference's uniform protocol); validation's count
  /// true: every training sample draws its sensor (count, pattern, noise) from `sensors` instead of
  /// `points` uniform samples; validation stays at `points` uniform samples so runs compare.
  bool sensor_range = false;
  data::SensorRange sensors;
  int64_t frames = 1000;     ///< synthetic: training frames per epoch
  int64_t val_frames = 50;   ///< synthetic: validation frames (other seeds); 0 = no validation
  /// synthetic: consecutive frames of one scene (one camera path); fewer = more scenes per epoch.
  int64_t frames_per_scene = 25;
  uint64_t seed = 43;        ///< scene seeds (synthetic) and the sparse-sampling stream
  int64_t workers = 0;       ///< loader threads; 0 = load on the training thread
  int64_t height = 256;      ///< synthetic: rendered frame size (= the model's input size)
  int64_t width = 320;
  /// synthetic: every scene draws its renderer settings from the training ranges
  /// (synthetic/scene_randomization.h) instead of the renderer's defaults.
  bool randomize = true;
  /// The reference's training augmentation (flip, rotation, zoom, colour jitter, crop back to
  /// height x width; NETWORK.md §11.6).
  bool augment = true;
  /// Training only: the probability that a sample's RGB is flattened to its mean colour
  /// (data::SampleProcessing::rgb_dropout). 0 = the reference's training.
  double rgb_dropout = 0.0;
  /// Training only: the probability that a sample's RGB is relit (data::SampleProcessing::relight:
  /// exposure, gamma, tissue colour and a smooth gain field beyond the renderer's ranges). 0 = the
  /// reference's training.
  double relight = 0.0;
  /// Training only: the probability that a sample's surface is reshaped before its sparse depth is
  /// drawn (data::SampleProcessing::depth_warp: a smooth gain on the ground-truth depth, the image
  /// as rendered). 0 = the reference's training.
  double depth_warp = 0.0;
};

/// AdamW over all parameters, no parameter groups (NETWORK.md §11.5).
struct OptimizerOptions {
  double lr = 5e-4;  ///< lr0, the rate after warm-up and before the first milestone
  double weight_decay = 0.01;
  std::array<double, 2> betas{0.9, 0.999};
  double eps = 1e-8;
};

/// Linear warm-up over the first epochs, then MultiStep decay (see lr_schedule.h).
struct ScheduleOptions {
  int64_t warmup_epochs = 1;  ///< 0 = no warm-up
  /// Epochs after which the rate is multiplied by `gamma` (strictly increasing, >= 1).
  std::vector<int64_t> milestones{18, 24, 28, 32, 36};
  double gamma = 0.5;
};

/// The loss (NETWORK.md §11.2-11.4): weights of the four terms plus the shared clamps.
struct LossOptions {
  LossWeights weights;        ///< l1 1, l2 1, grad 10, noise 10
  double max_depth_mm = 100;  ///< GT and predictions are clamped to [0, max_depth_mm]
  double gamma = 0.9;         ///< sequence weighting: iteration k of N weighs gamma^(N-1-k)
  /// The deployed term (weights.deployed) in units of the nearest fill's error on the same frame
  /// (train/deployed_depth.h, deployed_depth_loss): what the acceptance measures, a gain over the
  /// baseline per frame. false = in mm, every frame weighed by its own error (sparse frames lead).
  bool deployed_relative = false;
  /// With deployed_relative, the nearest fill's error is taken as at least this (mm; its square for
  /// the L2 part): below the training sensors' depth noise a smaller baseline error is no target.
  double deployed_floor_mm = 0.5;
};

struct TrainOptions {
  TrainDataOptions data;
  /// A model preset (paper, small, tiny) or the path of a model YAML (config/model/); a relative
  /// path is taken from the working directory.
  std::string model = "paper";
  std::string init_weights;  ///< safetensors file to initialise from ("" = random init)
  /// Only tensors whose name starts with this are loaded from `init_weights`, e.g. "backbone." for
  /// converted ImageNet encoder weights; "" = all tensors.
  std::string init_prefix;
  OptimizerOptions optimizer;
  ScheduleOptions schedule;
  int64_t epochs = 36;
  int64_t batch_size = 5;  ///< per process (the loss is divided by it, NETWORK.md §11.4)
  int64_t max_steps = 0;   ///< stop after this many optimizer steps in total; 0 = no limit
  LossOptions loss;
  int64_t checkpoint_every_steps = 500;  ///< 0 = only at the end of every epoch
  int64_t keep_checkpoints = 3;          ///< newest step checkpoints kept (older ones deleted)
  /// Abort after this many consecutive steps with a non-finite loss or gradient (each such step is
  /// skipped without updating the parameters).
  int64_t max_consecutive_nonfinite = 5;
  uint64_t seed = 43;  ///< run seed: initialisation, data order, per-step noise
  std::string device = "cpu";  ///< "cpu", "cuda" or "cuda:N"
  /// "fp32", or "bf16": the forward under autocast (weights, gradients and the optimizer stay
  /// float32). fp16 is not offered: it would need loss scaling.
  std::string precision = "fp32";
  int64_t threads = 2;         ///< intra-op threads (DESIGN.md §1: small on shared cores)
  /// Several ranks: how long a rank waits in a collective before the run fails with an error. The
  /// other ranks wait this long while rank 0 validates and writes checkpoints, so it must exceed
  /// the longest validation (the paper preset's on a CPU takes longer than Gloo's 10 minutes).
  double collective_timeout_s = 1800.0;
  std::string out_dir = "runs/train";

  /// Throws std::invalid_argument whose message starts with the quoted dotted key of the first
  /// invalid value ("'optimizer.lr' must be a finite number > 0, got -1").
  void validate() const;
};

const char* to_string(DataFormat v);
/// Parses the lower-case names printed by to_string; throws std::invalid_argument otherwise.
DataFormat parse_data_format(const std::string& s);

/// Parses a YAML or JSON document and validates it. Throws io::ConfigError naming `source` and the
/// key for unknown keys, wrong types and invalid values.
TrainOptions train_options_from_string(const std::string& document, const std::string& source = "<string>");
/// Reads and validates a YAML file (config/train/NAME.yaml). io::ConfigError as above, or when the
/// file cannot be read.
TrainOptions load_train_options(const std::string& path);
/// Every field as one JSON object (round-trips through train_options_from_string).
std::string train_options_to_json(const TrainOptions& options);

// The fields, once, for io::read_options / io::write_options (found by argument-dependent lookup).

template <typename V>
void visit(V& v, LossWeights& o) {
  v.field("l1", o.l1);
  v.field("l2", o.l2);
  v.field("grad", o.grad);
  v.field("noise", o.noise);
  v.field("deployed", o.deployed);
}

template <typename V>
void visit(V& v, TrainDataOptions& o) {
  v.enum_field("format", o.format, parse_data_format);
  v.field("dir", o.dir);
  v.field("split", o.split);
  v.field("points", o.points);
  v.field("sensor_range", o.sensor_range);
  visit_child(v, "sensors", o.sensors);
  v.field("frames", o.frames);
  v.field("val_frames", o.val_frames);
  v.field("frames_per_scene", o.frames_per_scene);
  v.field("seed", o.seed);
  v.field("workers", o.workers);
  v.field("height", o.height);
  v.field("width", o.width);
  v.field("randomize", o.randomize);
  v.field("augment", o.augment);
  v.field("rgb_dropout", o.rgb_dropout);
  v.field("relight", o.relight);
  v.field("depth_warp", o.depth_warp);
}

template <typename V>
void visit(V& v, OptimizerOptions& o) {
  v.field("lr", o.lr);
  v.field("weight_decay", o.weight_decay);
  v.field("betas", o.betas);
  v.field("eps", o.eps);
}

template <typename V>
void visit(V& v, ScheduleOptions& o) {
  v.field("warmup_epochs", o.warmup_epochs);
  v.field("milestones", o.milestones);
  v.field("gamma", o.gamma);
}

/// The weights sit beside the clamps in one `loss` mapping: {l1, l2, grad, noise, deployed, max_depth_mm, gamma}.
template <typename V>
void visit(V& v, LossOptions& o) {
  visit(v, o.weights);
  v.field("max_depth_mm", o.max_depth_mm);
  v.field("gamma", o.gamma);
  v.field("deployed_relative", o.deployed_relative);
  v.field("deployed_floor_mm", o.deployed_floor_mm);
}

template <typename V>
void visit(V& v, TrainOptions& o) {
  visit_child(v, "data", o.data);
  v.field("model", o.model);
  v.field("init_weights", o.init_weights);
  v.field("init_prefix", o.init_prefix);
  visit_child(v, "optimizer", o.optimizer);
  visit_child(v, "schedule", o.schedule);
  v.field("epochs", o.epochs);
  v.field("batch_size", o.batch_size);
  v.field("max_steps", o.max_steps);
  visit_child(v, "loss", o.loss);
  v.field("checkpoint_every_steps", o.checkpoint_every_steps);
  v.field("keep_checkpoints", o.keep_checkpoints);
  v.field("max_consecutive_nonfinite", o.max_consecutive_nonfinite);
  v.field("seed", o.seed);
  v.field("device", o.device);
  v.field("precision", o.precision);
  v.field("threads", o.threads);
  v.field("collective_timeout_s", o.collective_timeout_s);
  v.field("out_dir", o.out_dir);
}

}  // namespace endoddc::train

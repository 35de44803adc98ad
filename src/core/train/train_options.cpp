#include "endoddc/train/train_options.h"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "endoddc/data/data_error.h"
#include "endoddc/io/options_document.h"
#include "endoddc/model/input_rules.h"

namespace endoddc::train {

namespace {

template <typename T>
std::string shown(const T& value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

template <typename T>
void require(bool ok, const std::string& key, const std::string& what, const T& value) {
  if (!ok) throw std::invalid_argument("'" + key + "' " + what + ", got " + shown(value));
}

void require_finite_at_least(double value, double low, const std::string& key) {
  require(std::isfinite(value) && value >= low, key, "must be a finite number >= " + shown(low), value);
}

void require_finite_above(double value, double low, const std::string& key) {
  require(std::isfinite(value) && value > low, key, "must be a finite number > " + shown(low), value);
}

// "cpu", "cuda" or "cuda:N": checked by syntax only, so a checkpoint written on a GPU machine can
// still be read (and inspected) where no GPU is present.
bool is_device_name(const std::string& name) {
  if (name == "cpu" || name == "cuda") return true;
  const std::string prefix = "cuda:";
  if (name.rfind(prefix, 0) != 0 || name.size() == prefix.size()) return false;
  for (size_t i = prefix.size(); i < name.size(); ++i)
    if (name[i] < '0' || name[i] > '9') return false;
  return true;
}

}  // namespace

const char* to_string(DataFormat v) {
  switch (v) {
    case DataFormat::kSynthetic: return "synthetic";
    case DataFormat::kC3vd: return "c3vd";
    case DataFormat::kH5: return "h5";
  }
  return "?";
}

DataFormat parse_data_format(const std::string& s) {
  if (s == "synthetic") return DataFormat::kSynthetic;
  if (s == "c3vd") return DataFormat::kC3vd;
  if (s == "h5") return DataFormat::kH5;
  throw std::invalid_argument("unknown data format '" + s + "' (known: synthetic, c3vd, h5)");
}

void TrainOptions::validate() const {
  // data
  if (data.format != DataFormat::kSynthetic)
    require(!data.dir.empty(), "data.dir", std::string("must name the dataset folder for format ") + to_string(data.format),
            "\"\"");
  if (data.format == DataFormat::kH5) require(!data.split.empty(), "data.split", "must name the JSON split file for format h5", "\"\"");
  require(data.points >= 1, "data.points", "must be >= 1", data.points);
  try {
    data.sensors.validate();
  } catch (const data::DataError& e) {
    throw std::invalid_argument(std::string("'data.sensors' ") + e.problem());
  }
  if (data.format == DataFormat::kSynthetic) {
    require(data.frames >= 1, "data.frames", "must be >= 1", data.frames);
    require(data.val_frames >= 0, "data.val_frames", "must be >= 0", data.val_frames);
    require(data.frames_per_scene >= 1, "data.frames_per_scene", "must be >= 1", data.frames_per_scene);
  }
  require(data.workers >= 0, "data.workers", "must be >= 0", data.workers);
  require(std::isfinite(data.rgb_dropout) && data.rgb_dropout >= 0.0 && data.rgb_dropout <= 1.0, "data.rgb_dropout",
          "must be in [0, 1]", data.rgb_dropout);
  require(std::isfinite(data.relight) && data.relight >= 0.0 && data.relight <= 1.0, "data.relight", "must be in [0, 1]",
          data.relight);
  require(std::isfinite(data.depth_warp) && data.depth_warp >= 0.0 && data.depth_warp <= 1.0, "data.depth_warp",
          "must be in [0, 1]", data.depth_warp);
  const std::string size_rule = "must be a multiple of " + std::to_string(model::kInputMultiple) + " of at least " +
                                std::to_string(model::kMinInputSide);
  for (const auto& [key, side] : {std::pair<const char*, int64_t>{"data.height", data.height},
                                  std::pair<const char*, int64_t>{"data.width", data.width}}) {
    require(side >= model::kMinInputSide && side % model::kInputMultiple == 0, key, size_rule, side);
  }

  require(!model.empty(), "model", "must name a preset or a model YAML file", "\"\"");
  require(init_prefix.empty() || !init_weights.empty(), "init_prefix", "needs init_weights", init_prefix);

  // optimizer
  require_finite_above(optimizer.lr, 0.0, "optimizer.lr");
  require_finite_at_least(optimizer.weight_decay, 0.0, "optimizer.weight_decay");
  for (size_t i = 0; i < optimizer.betas.size(); ++i)
    require(std::isfinite(optimizer.betas[i]) && optimizer.betas[i] >= 0.0 && optimizer.betas[i] < 1.0,
            "optimizer.betas", "entries must be in [0, 1)", optimizer.betas[i]);
  require_finite_at_least(optimizer.eps, 0.0, "optimizer.eps");

  // schedule
  require(schedule.warmup_epochs >= 0, "schedule.warmup_epochs", "must be >= 0", schedule.warmup_epochs);
  for (size_t i = 0; i < schedule.milestones.size(); ++i) {
    require(schedule.milestones[i] >= 1, "schedule.milestones", "entries must be >= 1", schedule.milestones[i]);
    if (i > 0)
      require(schedule.milestones[i] > schedule.milestones[i - 1], "schedule.milestones", "must be strictly increasing",
              schedule.milestones[i]);
  }
  require(std::isfinite(schedule.gamma) && schedule.gamma > 0.0 && schedule.gamma <= 1.0, "schedule.gamma",
          "must be in (0, 1]", schedule.gamma);

  require(epochs >= 1, "epochs", "must be >= 1", epochs);
  require(batch_size >= 1, "batch_size", "must be >= 1", batch_size);
  require(max_steps >= 0, "max_steps", "must be >= 0 (0 = no limit)", max_steps);

  // loss
  require_finite_at_least(loss.weights.l1, 0.0, "loss.l1");
  require_finite_at_least(loss.weights.l2, 0.0, "loss.l2");
  require_finite_at_least(loss.weights.grad, 0.0, "loss.grad");
  require_finite_at_least(loss.weights.noise, 0.0, "loss.noise");
  require_finite_at_least(loss.weights.deployed, 0.0, "loss.deployed");
  require_finite_above(loss.max_depth_mm, 0.0, "loss.max_depth_mm");
  require_finite_above(loss.deployed_floor_mm, 0.0, "loss.deployed_floor_mm");
  require(std::isfinite(loss.gamma) && loss.gamma > 0.0 && loss.gamma <= 1.0, "loss.gamma", "must be in (0, 1]",
          loss.gamma);

  require(checkpoint_every_steps >= 0, "checkpoint_every_steps", "must be >= 0 (0 = at epoch ends only)",
          checkpoint_every_steps);
  require(keep_checkpoints >= 1, "keep_checkpoints", "must be >= 1", keep_checkpoints);
  require(max_consecutive_nonfinite >= 1, "max_consecutive_nonfinite", "must be >= 1", max_consecutive_nonfinite);
  require_finite_above(collective_timeout_s, 0.0, "collective_timeout_s");
  require(is_device_name(device), "device", "must be cpu, cuda or cuda:N", device);
  require(precision == "fp32" || precision == "bf16", "precision",
          "must be fp32 or bf16 (fp16 would need loss scaling, which the trainer does not do)", precision);
  require(threads >= 1, "threads", "must be >= 1", threads);
  require(!out_dir.empty(), "out_dir", "must name the output folder", "\"\"");
}

TrainOptions train_options_from_string(const std::string& document, const std::string& source) {
  const YAML::Node root = io::parse_options_document(document, source);
  TrainOptions options;
  io::read_options(root, source, "train option", options);
  try {
    options.validate();
  } catch (const std::invalid_argument& e) {
    throw io::ConfigError(source + ": train option " + e.what());
  }
  return options;
}

TrainOptions load_train_options(const std::string& path) {
  return train_options_from_string(io::read_options_file(path), path);
}

std::string train_options_to_json(const TrainOptions& options) { return io::write_options(options).dump(); }

}  // namespace endoddc::train

#include "endoddc/train/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <type_traits>
#include <utility>

#include <ATen/CPUGeneratorImpl.h>
#include <nlohmann/json.hpp>

#include "endoddc/io/safetensors.h"
#include "endoddc/io/state_dict.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"

namespace endoddc::train {

namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

constexpr const char* kFormatKey = "format";
constexpr const char* kProgressKey = "progress";
constexpr const char* kOptimizerKey = "optimizer";
constexpr const char* kTrainOptionsKey = "train_options";
constexpr const char* kTrainingCallsKey = "model_training_calls";
constexpr const char* kModelPrefix = "model.";
constexpr const char* kOptimizerPrefix = "optimizer.";
constexpr const char* kRngTensor = "rng.cpu";
constexpr const char* kFilePrefix = "step_";
constexpr const char* kFileSuffix = ".safetensors";
constexpr int kStepDigits = 8;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw CheckpointError(source + ": " + what);
}

// The optimizer keys its per-parameter state by the parameter's TensorImpl: as the printed pointer
// in libtorch 1.x (std::string keys), as the pointer itself in 2.x (void* keys). Matching the map's
// key type keeps both working.
template <typename StateMap>
typename StateMap::key_type state_key(const StateMap&, const torch::Tensor& parameter) {
  using Key = typename StateMap::key_type;
  if constexpr (std::is_same_v<Key, std::string>) {
    std::ostringstream text;
    text << parameter.unsafeGetTensorImpl();  // what c10::guts::to_string does in 1.x
    return text.str();
  } else {
    return static_cast<Key>(parameter.unsafeGetTensorImpl());
  }
}

std::vector<torch::Tensor> optimizer_parameters(const torch::optim::Optimizer& optimizer) {
  std::vector<torch::Tensor> parameters;
  for (const auto& group : optimizer.param_groups())
    for (const auto& p : group.params()) parameters.push_back(p);
  return parameters;
}

const torch::optim::AdamWParamState* find_adamw_state(const torch::optim::AdamW& optimizer,
                                                      const torch::Tensor& parameter) {
  const auto& states = optimizer.state();
  const auto it = states.find(state_key(states, parameter));
  if (it == states.end()) return nullptr;
  return static_cast<const torch::optim::AdamWParamState*>(it->second.get());
}

Json group_json(const torch::optim::OptimizerParamGroup& group) {
  const auto& o = static_cast<const torch::optim::AdamWOptions&>(group.options());
  return Json{{"lr", o.lr()},
              {"weight_decay", o.weight_decay()},
              {"betas", {std::get<0>(o.betas()), std::get<1>(o.betas())}},
              {"eps", o.eps()},
              {"amsgrad", o.amsgrad()},
              {"params", group.params().size()}};
}

Json progress_json(const TrainingProgress& p) {
  Json json{{"epoch", p.epoch},
            {"step_in_epoch", p.step_in_epoch},
            {"step", p.step},
            {"data_seed", p.data_seed},
            {"consecutive_nonfinite", p.consecutive_nonfinite},
            {"best_val_rmse", nullptr},
            {"best_epoch", p.best_epoch}};
  // JSON has no infinity: null stands for "no validation yet".
  if (std::isfinite(p.best_val_rmse)) json["best_val_rmse"] = p.best_val_rmse;
  return json;
}

TrainingProgress parse_progress(const std::string& text, const std::string& source) {
  TrainingProgress p;
  try {
    const Json json = Json::parse(text);
    p.epoch = json.at("epoch").get<int64_t>();
    p.step_in_epoch = json.at("step_in_epoch").get<int64_t>();
    p.step = json.at("step").get<int64_t>();
    p.data_seed = json.at("data_seed").get<uint64_t>();
    p.consecutive_nonfinite = json.at("consecutive_nonfinite").get<int64_t>();
    const auto& best = json.at("best_val_rmse");
    p.best_val_rmse = best.is_null() ? std::numeric_limits<double>::infinity() : best.get<double>();
    p.best_epoch = json.at("best_epoch").get<int64_t>();
  } catch (const Json::exception& e) {
    fail(source, std::string("invalid progress metadata: ") + e.what());
  }
  if (p.epoch < 1 || p.step_in_epoch < 0 || p.step < 0 || p.consecutive_nonfinite < 0)
    fail(source, "invalid progress metadata: negative counters or epoch < 1");
  return p;
}

const std::string& metadata_at(const io::TensorFile& file, const char* key) {
  const auto it = file.metadata.find(key);
  if (it == file.metadata.end()) fail(file.source, std::string("no '") + key + "' metadata (not a training checkpoint?)");
  return it->second;
}

model::EndoDdcImpl* as_endoddc(torch::nn::Module& module) { return dynamic_cast<model::EndoDdcImpl*>(&module); }

void check_state(const TrainingState& state, const char* who) {
  if (!state.model) throw CheckpointError(std::string(who) + ": the training state has no model");
  if (!state.optimizer) throw CheckpointError(std::string(who) + ": the training state has no optimizer");
}

// Makes a new directory entry durable (the folder a checkpoint goes into).
void fsync_folder(const fs::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

bool parse_checkpoint_name(const std::string& name, int64_t& step) {
  const std::string prefix = kFilePrefix, suffix = kFileSuffix;
  if (name.size() <= prefix.size() + suffix.size()) return false;
  if (name.compare(0, prefix.size(), prefix) != 0) return false;
  if (name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) return false;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (digits.size() > 18 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return false;
  step = std::stoll(digits);
  return true;
}

bool is_stale_temporary(const std::string& name) {
  const std::string marker = std::string(kFileSuffix) + ".tmp";
  return name.rfind(kFilePrefix, 0) == 0 && name.find(marker) != std::string::npos;
}

// The AdamW state of one parameter as read from a file, converted to the parameter's device/dtype.
struct StagedParamState {
  size_t index = 0;
  int64_t step = 0;
  torch::Tensor exp_avg, exp_avg_sq, max_exp_avg_sq;
};

}  // namespace

std::string checkpoint_path(const std::string& dir, int64_t step) {
  char digits[32];
  std::snprintf(digits, sizeof digits, "%0*lld", kStepDigits, static_cast<long long>(step));
  return (fs::path(dir) / (std::string(kFilePrefix) + digits + kFileSuffix)).string();
}

std::vector<CheckpointFile> list_checkpoints(const std::string& dir) {
  std::vector<CheckpointFile> files;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    int64_t step = 0;
    if (entry.is_regular_file(ec) && parse_checkpoint_name(entry.path().filename().string(), step))
      files.push_back({step, entry.path().string()});
  }
  std::sort(files.begin(), files.end(), [](const CheckpointFile& a, const CheckpointFile& b) { return a.step < b.step; });
  return files;
}

std::vector<std::string> remove_stale_temporaries(const std::string& dir) {
  std::vector<std::string> removed;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return removed;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!is_stale_temporary(entry.path().filename().string())) continue;
    std::error_code remove_error;
    if (fs::remove(entry.path(), remove_error)) removed.push_back(entry.path().string());
  }
  std::sort(removed.begin(), removed.end());
  return removed;
}

std::string save_checkpoint(const std::string& dir, const TrainingState& state, int64_t keep) {
  check_state(state, "save_checkpoint");
  const std::string path = checkpoint_path(dir, state.progress.step);

  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  for (const auto& [name, tensor] : io::ordered_state_dict(*state.model))
    tensors.emplace_back(kModelPrefix + name, tensor.detach());

  const auto parameters = optimizer_parameters(*state.optimizer);
  for (size_t i = 0; i < parameters.size(); ++i) {
    const auto* s = find_adamw_state(*state.optimizer, parameters[i]);
    if (s == nullptr) continue;
    const std::string prefix = kOptimizerPrefix + std::to_string(i) + ".";
    tensors.emplace_back(prefix + "exp_avg", s->exp_avg());
    tensors.emplace_back(prefix + "exp_avg_sq", s->exp_avg_sq());
    tensors.emplace_back(prefix + "step", torch::tensor(static_cast<int64_t>(s->step()), torch::kInt64));
    if (s->max_exp_avg_sq().defined()) tensors.emplace_back(prefix + "max_exp_avg_sq", s->max_exp_avg_sq());
  }
  if (state.cpu_rng_state.defined()) tensors.emplace_back(kRngTensor, state.cpu_rng_state);

  Json groups = Json::array();
  for (const auto& group : state.optimizer->param_groups()) groups.push_back(group_json(group));
  std::map<std::string, std::string> metadata{
      {kFormatKey, kCheckpointFormat},
      {kProgressKey, progress_json(state.progress).dump()},
      {kOptimizerKey, Json{{"parameters", parameters.size()}, {"groups", groups}}.dump()},
      {kTrainOptionsKey, state.train_options_json},
  };
  if (auto* endoddc = as_endoddc(*state.model)) {
    metadata[model::kModelOptionsMetadataKey] = model::model_options_to_json(endoddc->options());
    metadata[kTrainingCallsKey] = std::to_string(endoddc->training_calls());
  }

  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    fs::create_directories(dir, ec);
    if (ec) throw io::TensorFileError(path + ": cannot create the checkpoint folder: " + ec.message());
    fsync_folder(fs::absolute(dir).parent_path());
  }
  io::write_safetensors(path, tensors, metadata);

  if (keep > 0) {
    auto files = list_checkpoints(dir);
    const auto excess = static_cast<int64_t>(files.size()) - keep;
    for (int64_t i = 0, removed = 0; i < static_cast<int64_t>(files.size()) && removed < excess; ++i) {
      if (files[i].path == path) continue;
      std::error_code remove_error;
      fs::remove(files[i].path, remove_error);
      ++removed;
    }
  }
  return path;
}

void load_checkpoint(const std::string& path, TrainingState& state) {
  check_state(state, "load_checkpoint");
  const io::TensorFile file = io::read_safetensors(path);  // TensorFileError when truncated or corrupt

  if (metadata_at(file, kFormatKey) != kCheckpointFormat)
    fail(path, "format '" + metadata_at(file, kFormatKey) + "', expected '" + kCheckpointFormat + "'");
  const TrainingProgress progress = parse_progress(metadata_at(file, kProgressKey), path);
  const std::string& train_options_json = metadata_at(file, kTrainOptionsKey);

  // The model: same architecture, and for an EndoDdc the same options.
  auto* endoddc = as_endoddc(*state.model);
  uint64_t training_calls = 0;
  if (endoddc != nullptr) {
    const auto stored = file.metadata.find(model::kModelOptionsMetadataKey);
    if (stored == file.metadata.end()) fail(path, "holds no model options but the model is an EndoDdc");
    const Json expected = Json::parse(model::model_options_to_json(endoddc->options()));
    Json found;
    try {
      found = Json::parse(model::model_options_to_json(model::model_options_from_string(stored->second, path)));
    } catch (const std::exception& e) {
      fail(path, std::string("invalid model options: ") + e.what());
    }
    if (found != expected)
      fail(path, "was written for other model options: " + found.dump() + "; the model has " + expected.dump());
    try {
      training_calls = std::stoull(metadata_at(file, kTrainingCallsKey));
    } catch (const std::logic_error&) {
      fail(path, "invalid model_training_calls metadata");
    }
  }
  io::TensorFile model_file;
  model_file.source = path;
  const std::string model_prefix = kModelPrefix;
  for (const auto& name : file.names) {
    if (name.rfind(model_prefix, 0) != 0) continue;
    const std::string bare = name.substr(model_prefix.size());
    model_file.names.push_back(bare);
    model_file.tensors.emplace(bare, file.tensors.at(name));
  }

  // The optimizer: the same parameter count and group layout, state shapes equal to the parameters'.
  auto& optimizer = *state.optimizer;
  const auto parameters = optimizer_parameters(optimizer);
  Json optimizer_json;
  try {
    optimizer_json = Json::parse(metadata_at(file, kOptimizerKey));
  } catch (const Json::exception& e) {
    fail(path, std::string("invalid optimizer metadata: ") + e.what());
  }
  std::vector<torch::optim::AdamWOptions> group_options;
  try {
    if (optimizer_json.at("parameters").get<size_t>() != parameters.size())
      fail(path, "optimizer state for " + optimizer_json.at("parameters").dump() + " parameters, the optimizer has " +
                     std::to_string(parameters.size()));
    const auto& groups = optimizer_json.at("groups");
    if (groups.size() != optimizer.param_groups().size())
      fail(path, "optimizer state with " + std::to_string(groups.size()) + " param groups, the optimizer has " +
                     std::to_string(optimizer.param_groups().size()));
    for (size_t g = 0; g < groups.size(); ++g) {
      const auto& j = groups[g];
      if (j.at("params").get<size_t>() != optimizer.param_groups()[g].params().size())
        fail(path, "param group " + std::to_string(g) + " has another parameter count");
      torch::optim::AdamWOptions o(j.at("lr").get<double>());
      o.weight_decay(j.at("weight_decay").get<double>());
      o.betas(std::make_tuple(j.at("betas").at(0).get<double>(), j.at("betas").at(1).get<double>()));
      o.eps(j.at("eps").get<double>());
      o.amsgrad(j.at("amsgrad").get<bool>());
      group_options.push_back(o);
    }
  } catch (const Json::exception& e) {
    fail(path, std::string("invalid optimizer metadata: ") + e.what());
  }

  std::vector<StagedParamState> staged;
  size_t optimizer_tensors = 0;
  for (size_t i = 0; i < parameters.size(); ++i) {
    const std::string prefix = kOptimizerPrefix + std::to_string(i) + ".";
    const bool has_any = file.contains(prefix + "exp_avg") || file.contains(prefix + "exp_avg_sq") ||
                         file.contains(prefix + "step") || file.contains(prefix + "max_exp_avg_sq");
    if (!has_any) continue;
    const auto& p = parameters[i];
    const auto options = p.options().requires_grad(false);
    const auto like_parameter = [&](const std::string& name) {
      const auto& t = file.at(name);  // TensorFileError naming a missing part
      if (t.sizes() != p.sizes())
        fail(path, name + " has shape " + c10::str(t.sizes()) + ", the parameter has " + c10::str(p.sizes()));
      ++optimizer_tensors;
      // A copy of its own on the parameter's device: the optimizer updates it in place.
      return t.to(options, /*non_blocking=*/false, /*copy=*/true);
    };
    StagedParamState s;
    s.index = i;
    s.exp_avg = like_parameter(prefix + "exp_avg");
    s.exp_avg_sq = like_parameter(prefix + "exp_avg_sq");
    if (file.contains(prefix + "max_exp_avg_sq")) s.max_exp_avg_sq = like_parameter(prefix + "max_exp_avg_sq");
    const auto& step = file.at(prefix + "step");
    if (step.numel() != 1 || step.scalar_type() != torch::kInt64) fail(path, prefix + "step must be one int64");
    ++optimizer_tensors;
    s.step = step.item<int64_t>();
    staged.push_back(std::move(s));
  }
  size_t optimizer_in_file = 0;
  for (const auto& name : file.names)
    if (name.rfind(kOptimizerPrefix, 0) == 0) ++optimizer_in_file;
  if (optimizer_in_file != optimizer_tensors)
    fail(path, std::to_string(optimizer_in_file - optimizer_tensors) +
                   " optimizer tensors do not belong to any parameter of the optimizer");

  torch::Tensor rng_state;
  if (file.contains(kRngTensor)) {
    rng_state = file.at(kRngTensor);
    if (rng_state.scalar_type() != torch::kUInt8 || rng_state.dim() != 1) fail(path, "rng.cpu must be a uint8 vector");
  }

  // Everything checked: the model load is strict and copies nothing when it throws, so `state` is
  // still untouched if it does.
  io::load_state_dict(*state.model, model_file, /*strict=*/true);
  if (endoddc != nullptr) endoddc->set_training_calls(training_calls);

  auto& states = optimizer.state();
  states.clear();
  for (auto& s : staged) {
    auto param_state = std::make_unique<torch::optim::AdamWParamState>();
    param_state->step(s.step);
    param_state->exp_avg(s.exp_avg);
    param_state->exp_avg_sq(s.exp_avg_sq);
    if (s.max_exp_avg_sq.defined()) param_state->max_exp_avg_sq(s.max_exp_avg_sq);
    states[state_key(states, parameters[s.index])] = std::move(param_state);
  }
  for (size_t g = 0; g < group_options.size(); ++g)
    static_cast<torch::optim::AdamWOptions&>(optimizer.param_groups()[g].options()) = group_options[g];

  state.progress = progress;
  state.train_options_json = train_options_json;
  state.cpu_rng_state = rng_state;
}

std::optional<ResumedCheckpoint> load_latest_checkpoint(const std::string& dir, TrainingState& state,
                                                        bool remove_temporaries) {
  check_state(state, "load_latest_checkpoint");
  ResumedCheckpoint resumed;
  if (remove_temporaries) resumed.removed_temporaries = remove_stale_temporaries(dir);
  const auto files = list_checkpoints(dir);
  if (files.empty()) return std::nullopt;
  for (auto it = files.rbegin(); it != files.rend(); ++it) {
    try {
      load_checkpoint(it->path, state);
      resumed.path = it->path;
      resumed.step = it->step;
      return resumed;
    } catch (const std::exception& e) {
      // what() of the tensor-file and checkpoint errors already names the file.
      resumed.skipped.push_back(e.what());
    }
  }
  std::string reasons;
  for (const auto& reason : resumed.skipped) reasons += "\n  " + reason;
  throw CheckpointError(dir + ": none of the " + std::to_string(files.size()) + " checkpoints loads:" + reasons);
}

torch::Tensor capture_cpu_rng_state() {
  auto generator = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(generator.mutex());
  return generator.get_state();
}

void restore_cpu_rng_state(const torch::Tensor& state) {
  TORCH_CHECK(state.defined() && state.scalar_type() == torch::kUInt8 && state.dim() == 1,
              "restore_cpu_rng_state: expected a uint8 vector from capture_cpu_rng_state");
  auto generator = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(generator.mutex());
  generator.set_state(state);
}

}  // namespace endoddc::train

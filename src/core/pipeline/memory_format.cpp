#include "endoddc/pipeline/memory_format.h"

#include <set>

#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

struct StageModules {
  const char* stage;
  std::vector<std::string> modules;  // EndoDdc's registered children that the stage runs
};

// In the order the network runs them. Upsampling has no weights: its mask comes from the depth GRU.
const std::vector<StageModules>& stage_modules() {
  static const std::vector<StageModules> table{
      {"backbone", {"backbone"}},
      {"gru", {"update_block", "update_depth"}},
      {"diffusion", {"lrdm"}},
      {"spn", {"prop_layer"}},
  };
  return table;
}

const StageModules* find_stage(const std::string& stage) {
  for (const auto& entry : stage_modules()) {
    if (stage == entry.stage) return &entry;
  }
  return nullptr;
}

}  // namespace

void check_channels_last_stages(const std::vector<std::string>& stages) {
  std::set<std::string> seen;
  for (const auto& stage : stages) {
    if (find_stage(stage) == nullptr) {
      std::string known;
      for (const auto& entry : stage_modules()) known += (known.empty() ? "" : ", ") + std::string(entry.stage);
      throw io::ConfigError("unknown stage '" + stage + "' (one of " + known + ")");
    }
    if (!seen.insert(stage).second) throw io::ConfigError("stage '" + stage + "' is listed twice");
  }
}

void apply_channels_last(model::EndoDdc& model, const std::vector<std::string>& stages) {
  check_channels_last_stages(stages);
  if (stages.empty()) return;
  const auto children = model->named_children();
  torch::NoGradGuard no_grad;
  for (const auto& stage : stages) {
    for (const auto& name : find_stage(stage)->modules) {
      const auto* child = children.find(name);
      TORCH_CHECK(child != nullptr, "apply_channels_last: the model has no module '", name, "'");
      for (auto& parameter : (*child)->parameters()) {
        if (parameter.dim() == 4) parameter.set_data(parameter.contiguous(at::MemoryFormat::ChannelsLast));
      }
    }
  }
}

}  // namespace endoddc::pipeline

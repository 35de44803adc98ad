#include "endoddc/pipeline/memory_format.h"

#include <algorithm>
#include <map>
#include <set>

#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

// The modules of EndoDdc (their registered names) that each stage runs. Upsampling has no weights:
// its mask comes from the depth GRU.
const std::map<std::string, std::vector<std::string>>& stage_modules() {
  static const std::map<std::string, std::vector<std::string>> modules{
      {"backbone", {"backbone"}},
      {"gru", {"update_block", "update_depth"}},
      {"diffusion", {"lrdm"}},
      {"spn", {"prop_layer"}},
  };
  return modules;
}

}  // namespace

const std::vector<std::string>& channels_last_stages() {
  static const std::vector<std::string> stages{"backbone", "gru", "diffusion", "spn"};
  return stages;
}

void check_channels_last_stages(const std::vector<std::string>& stages) {
  std::set<std::string> seen;
  for (const auto& stage : stages) {
    if (stage_modules().count(stage) == 0) {
      std::string known;
      for (const auto& name : channels_last_stages()) known += (known.empty() ? "" : ", ") + name;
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
    for (const auto& name : stage_modules().at(stage)) {
      const auto* child = children.find(name);
      TORCH_CHECK(child != nullptr, "apply_channels_last: the model has no module '", name, "'");
      for (auto& parameter : (*child)->parameters()) {
        if (parameter.dim() == 4) parameter.set_data(parameter.contiguous(at::MemoryFormat::ChannelsLast));
      }
    }
  }
}

}  // namespace endoddc::pipeline

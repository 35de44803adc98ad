#include "endoddc/io/state_dict.h"

#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "endoddc/io/shape_format.h"

namespace endoddc::io {
namespace {

constexpr size_t kNamesPerKindInSummary = 10;

std::string join_names(const std::vector<std::string>& names) {
  std::string text;
  for (size_t i = 0; i < names.size() && i < kNamesPerKindInSummary; ++i) text += (i ? ", " : "") + names[i];
  if (names.size() > kNamesPerKindInSummary)
    text += ", ... (" + std::to_string(names.size() - kNamesPerKindInSummary) + " more)";
  return text;
}

}  // namespace

std::vector<std::pair<std::string, torch::Tensor>> ordered_state_dict(const torch::nn::Module& module) {
  std::vector<std::pair<std::string, torch::Tensor>> entries;
  const auto add_own = [&entries](const std::string& prefix, const torch::nn::Module& owner) {
    for (const auto& parameter : owner.named_parameters(/*recurse=*/false))
      if (parameter.value().defined()) entries.emplace_back(prefix + parameter.key(), parameter.value());
    for (const auto& buffer : owner.named_buffers(/*recurse=*/false))
      if (buffer.value().defined()) entries.emplace_back(prefix + buffer.key(), buffer.value());
  };
  // The root is visited by reference: named_modules() with include_self needs it held in a shared_ptr.
  add_own("", module);
  for (const auto& item : module.named_modules(/*name_prefix=*/"", /*include_self=*/false))
    add_own(item.key() + ".", *item.value());
  return entries;
}

bool LoadReport::ok() const { return missing.empty() && unexpected.empty() && mismatched.empty(); }

std::string LoadReport::summary() const {
  std::ostringstream text;
  text << loaded << " loaded, " << missing.size() << " missing, " << unexpected.size() << " unexpected, "
       << mismatched.size() << " shape-mismatched";
  if (!missing.empty()) text << "; missing: " << join_names(missing);
  if (!unexpected.empty()) text << "; unexpected: " << join_names(unexpected);
  if (!mismatched.empty()) {
    text << "; mismatched:";
    for (size_t i = 0; i < mismatched.size() && i < kNamesPerKindInSummary; ++i)
      text << (i ? "," : "") << " " << mismatched[i].name << " (module " << format_shape(mismatched[i].expected)
           << ", file " << format_shape(mismatched[i].found) << ")";
    if (mismatched.size() > kNamesPerKindInSummary)
      text << ", ... (" << mismatched.size() - kNamesPerKindInSummary << " more)";
  }
  return text.str();
}

LoadReport load_state_dict(torch::nn::Module& module, const TensorFile& file, bool strict) {
  const auto targets = ordered_state_dict(module);
  LoadReport report;
  std::vector<std::pair<torch::Tensor, const torch::Tensor*>> copies;
  std::unordered_set<std::string> expected_names;
  for (const auto& [name, target] : targets) {
    expected_names.insert(name);
    const auto it = file.tensors.find(name);
    if (it == file.tensors.end()) {
      report.missing.push_back(name);
    } else if (it->second.sizes() != target.sizes()) {
      report.mismatched.push_back({name, target.sizes().vec(), it->second.sizes().vec()});
    } else {
      copies.emplace_back(target, &it->second);
    }
  }
  for (const auto& name : file.names)
    if (expected_names.count(name) == 0) report.unexpected.push_back(name);
  // A TensorFile assembled by hand may hold tensors that are not listed in names.
  if (file.tensors.size() != file.names.size()) {
    const std::unordered_set<std::string> listed(file.names.begin(), file.names.end());
    for (const auto& [name, tensor] : file.tensors)
      if (expected_names.count(name) == 0 && listed.count(name) == 0) report.unexpected.push_back(name);
  }

  if (strict && !report.ok()) {
    throw WeightsError("weights in " + (file.source.empty() ? std::string("<tensor file>") : file.source) +
                       " do not match the model: " + report.summary());
  }
  torch::NoGradGuard no_grad;
  for (auto& [target, source] : copies) {
    target.copy_(*source);  // copy_ converts dtype and device
    ++report.loaded;
  }
  return report;
}

void save_weights(const std::string& path, const torch::nn::Module& module,
                  const std::map<std::string, std::string>& metadata) {
  write_safetensors(path, ordered_state_dict(module), metadata);
}

std::string format_parameter_list(const std::vector<std::pair<std::string, torch::Tensor>>& tensors) {
  std::string text;
  for (const auto& [name, tensor] : tensors) text += name + "\t" + format_shape(tensor.sizes()) + "\n";
  return text;
}

}  // namespace endoddc::io

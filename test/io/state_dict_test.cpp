// Module weights by name: state_dict order, loading with a report, saving, the parameter list format.
#include "endoddc/io/state_dict.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/shared_paths.h"

namespace endoddc::io {
namespace {

namespace fs = std::filesystem;
using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

// Registration order deliberately differs from state_dict order: PyTorch lists a module's own
// parameters, then its own buffers, then its children (pre-order), whatever the order of registration.
struct InnerImpl : torch::nn::Module {
  InnerImpl() {
    bn = register_module("bn", torch::nn::BatchNorm2d(3));
    conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(2, 3, 1)));
  }
  torch::nn::BatchNorm2d bn{nullptr};
  torch::nn::Conv2d conv{nullptr};
};
TORCH_MODULE(Inner);

struct OuterImpl : torch::nn::Module {
  OuterImpl() {
    offsets = register_buffer("offsets", torch::arange(4, torch::kFloat32));
    inner = register_module("inner", Inner());
    scale = register_parameter("scale", torch::ones({1}));
    head = register_module("head", torch::nn::Sequential(torch::nn::Linear(3, 2), torch::nn::ReLU(),
                                                         torch::nn::Linear(torch::nn::LinearOptions(2, 1).bias(false))));
  }
  torch::Tensor offsets, scale;
  Inner inner{nullptr};
  torch::nn::Sequential head{nullptr};
};
TORCH_MODULE(Outer);

const std::vector<std::string> kOuterStateDictNames = {
    "scale",
    "offsets",
    "inner.bn.weight",
    "inner.bn.bias",
    "inner.bn.running_mean",
    "inner.bn.running_var",
    "inner.bn.num_batches_tracked",
    "inner.conv.weight",
    "inner.conv.bias",
    "head.0.weight",
    "head.0.bias",
    "head.2.weight",  // the bias-free Linear has an undefined bias, which PyTorch's state_dict omits
};

std::vector<std::string> names_of(const NamedTensors& tensors) {
  std::vector<std::string> names;
  for (const auto& entry : tensors) names.push_back(entry.first);
  return names;
}

TensorFile file_from(const NamedTensors& tensors, const std::string& source = "test.safetensors") {
  TensorFile file;
  file.source = source;
  for (const auto& [name, tensor] : tensors) {
    file.names.push_back(name);
    file.tensors[name] = tensor.detach().clone();
  }
  return file;
}

// Every tensor of the module set to distinct values, seeded.
void randomize(torch::nn::Module& module, uint64_t seed) {
  torch::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : ordered_state_dict(module)) {
    if (tensor.is_floating_point())
      tensor.copy_(torch::randn(tensor.sizes()));
    else
      tensor.fill_(static_cast<int64_t>(seed));
  }
}

NamedTensors snapshot(const torch::nn::Module& module) {
  NamedTensors copy;
  for (const auto& [name, tensor] : ordered_state_dict(module)) copy.emplace_back(name, tensor.detach().clone());
  return copy;
}

void expect_state_equal(const torch::nn::Module& module, const NamedTensors& expected) {
  const auto actual = ordered_state_dict(module);
  ASSERT_EQ(names_of(actual), names_of(expected));
  for (size_t i = 0; i < actual.size(); ++i)
    EXPECT_TRUE(torch::equal(actual[i].second, expected[i].second)) << actual[i].first;
}

TEST(OrderedStateDict, FollowsPyTorchStateDictOrder) {
  Outer model;
  const auto entries = ordered_state_dict(*model);
  EXPECT_EQ(names_of(entries), kOuterStateDictNames);
  // The entries are the module's own tensors, not copies.
  EXPECT_TRUE(entries[0].second.is_same(model->scale));
  EXPECT_TRUE(entries[7].second.is_same(model->inner->conv->weight));
  const torch::Tensor& tracked = entries[6].second;
  EXPECT_EQ(tracked.scalar_type(), torch::kInt64);
  EXPECT_EQ(tracked.dim(), 0);
}

TEST(OrderedStateDict, WorksOnAModuleNotHeldByASharedPtr) {
  InnerImpl inner;
  EXPECT_EQ(names_of(ordered_state_dict(inner)),
            (std::vector<std::string>{"bn.weight", "bn.bias", "bn.running_mean", "bn.running_var",
                                      "bn.num_batches_tracked", "conv.weight", "conv.bias"}));
}

TEST(LoadStateDict, RoundTripThroughASafetensorsFile) {
  const std::string folder = (fs::temp_directory_path() / ("endoddc_state_dict_" + std::to_string(::getpid()))).string();
  fs::create_directories(folder);
  const std::string path = folder + "/outer.safetensors";
  Outer source;
  randomize(*source, 3);
  save_weights(path, *source, {{"model_options", R"({"width": 3})"}});
  const TensorFile file = read_safetensors(path);
  EXPECT_EQ(file.names, kOuterStateDictNames);
  EXPECT_EQ(file.metadata.at("model_options"), R"({"width": 3})");
  EXPECT_EQ(file.at("inner.bn.num_batches_tracked").scalar_type(), torch::kInt64);

  Outer target;
  randomize(*target, 4);
  const LoadReport report = load_state_dict(*target, file);
  EXPECT_TRUE(report.ok()) << report.summary();
  EXPECT_EQ(report.loaded, kOuterStateDictNames.size());
  expect_state_equal(*target, snapshot(*source));
  EXPECT_EQ(target->inner->bn->num_batches_tracked.item<int64_t>(), 3);
  // Loading keeps parameters trainable leaves.
  EXPECT_TRUE(target->scale.requires_grad());
  EXPECT_TRUE(target->scale.is_leaf());
  EXPECT_FALSE(target->scale.grad_fn());
  fs::remove_all(folder);
}

TEST(LoadStateDict, ConvertsDtypeToTheModuleTensors) {
  Outer source;
  randomize(*source, 5);
  NamedTensors as_double;
  for (const auto& [name, tensor] : ordered_state_dict(*source))
    as_double.emplace_back(name, tensor.is_floating_point() ? tensor.to(torch::kFloat64) : tensor.to(torch::kInt32));
  Outer target;
  const LoadReport report = load_state_dict(*target, file_from(as_double));
  EXPECT_TRUE(report.ok()) << report.summary();
  EXPECT_EQ(target->scale.scalar_type(), torch::kFloat32);
  EXPECT_EQ(target->inner->bn->num_batches_tracked.scalar_type(), torch::kInt64);
  expect_state_equal(*target, snapshot(*source));
}

TensorFile damaged_file(const Outer& source) {
  NamedTensors tensors;
  for (const auto& [name, tensor] : ordered_state_dict(*source)) {
    if (name == "inner.bn.running_var") continue;                        // missing
    if (name == "head.0.weight") {
      tensors.emplace_back(name, torch::zeros({3, 2}));  // module has [2, 3]
      continue;
    }
    tensors.emplace_back(name, tensor);
  }
  tensors.emplace_back("head.2.bias", torch::zeros({1}));  // unexpected
  tensors.emplace_back("extra.weight", torch::zeros({5}));  // unexpected
  return file_from(tensors, "damaged.safetensors");
}

TEST(LoadStateDict, StrictThrowsWithTheSummaryAndLeavesTheModuleUnchanged) {
  Outer source;
  randomize(*source, 6);
  Outer target;
  randomize(*target, 7);
  const NamedTensors before = snapshot(*target);
  try {
    load_state_dict(*target, damaged_file(source));
    FAIL() << "no exception";
  } catch (const WeightsError& error) {
    const std::string message = error.what();
    for (const char* fragment : {"damaged.safetensors", "1 missing", "2 unexpected", "1 shape-mismatched",
                                 "inner.bn.running_var", "head.2.bias", "extra.weight",
                                 "head.0.weight (module [2, 3], file [3, 2])"})
      EXPECT_NE(message.find(fragment), std::string::npos) << fragment << " not in: " << message;
  }
  expect_state_equal(*target, before);
}

TEST(LoadStateDict, NonStrictReportsAndCopiesOnlyWhatMatches) {
  Outer source;
  randomize(*source, 8);
  Outer target;
  randomize(*target, 9);
  const NamedTensors before = snapshot(*target);
  const LoadReport report = load_state_dict(*target, damaged_file(source), /*strict=*/false);
  EXPECT_FALSE(report.ok());
  EXPECT_EQ(report.missing, std::vector<std::string>{"inner.bn.running_var"});
  EXPECT_EQ(report.unexpected, (std::vector<std::string>{"head.2.bias", "extra.weight"}));
  ASSERT_EQ(report.mismatched.size(), 1u);
  EXPECT_EQ(report.mismatched[0].name, "head.0.weight");
  EXPECT_EQ(report.mismatched[0].expected, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(report.mismatched[0].found, (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(report.loaded, kOuterStateDictNames.size() - 2);
  // Missing and mis-shaped tensors keep their values; the rest come from the file.
  EXPECT_TRUE(torch::equal(target->inner->bn->running_var, before[5].second));
  EXPECT_TRUE(torch::equal(target->head[0]->as<torch::nn::Linear>()->weight, before[9].second));
  EXPECT_TRUE(torch::equal(target->inner->conv->weight, source->inner->conv->weight));
  EXPECT_TRUE(torch::equal(target->scale, source->scale));
}

TEST(LoadReport, SummaryListsAFewNamesOfEachKind) {
  LoadReport report;
  EXPECT_TRUE(report.ok());
  for (int i = 0; i < 15; ++i) report.missing.push_back("layer" + std::to_string(i) + ".weight");
  EXPECT_FALSE(report.ok());
  const std::string summary = report.summary();
  EXPECT_NE(summary.find("15 missing"), std::string::npos) << summary;
  EXPECT_NE(summary.find("layer9.weight"), std::string::npos) << summary;
  EXPECT_EQ(summary.find("layer10.weight"), std::string::npos) << summary;
  EXPECT_NE(summary.find("5 more"), std::string::npos) << summary;
}

TEST(FormatParameterList, NameTabShapeOneLineEach) {
  const NamedTensors tensors = {{"backbone.conv.weight", torch::zeros({64, 192, 1, 5})},
                                {"bn.num_batches_tracked", torch::tensor(int64_t{0})},
                                {"empty", torch::zeros({0})}};
  EXPECT_EQ(format_parameter_list(tensors),
            "backbone.conv.weight\t[64, 192, 1, 5]\nbn.num_batches_tracked\t[]\nempty\t[0]\n");
  EXPECT_EQ(format_parameter_list({}), "");
}

std::vector<int64_t> parse_shape(const std::string& text) {
  std::vector<int64_t> shape;
  std::string inner = text.substr(1, text.size() - 2);
  std::stringstream stream(inner);
  std::string item;
  while (std::getline(stream, item, ',')) shape.push_back(std::stoll(item));
  return shape;
}

TEST(FormatParameterList, ReproducesTheReferenceListColumns) {
  std::ifstream in(test::shared_dir() + "/reference/endoddc_state_dict.tsv");
  ASSERT_TRUE(in) << "reference list not found";
  NamedTensors tensors;
  std::string expected;
  std::string line;
  const torch::Tensor one = torch::zeros({1});
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto tab1 = line.find('\t');
    const auto tab2 = line.find('\t', tab1 + 1);
    ASSERT_NE(tab2, std::string::npos) << line;
    const std::string name = line.substr(0, tab1);
    const std::string shape_text = line.substr(tab1 + 1, tab2 - tab1 - 1);
    const auto shape = parse_shape(shape_text);
    // Expanded views carry the shape without allocating the paper-sized model.
    tensors.emplace_back(name, shape.empty() ? torch::zeros({}) : one.expand(shape));
    expected += name + "\t" + shape_text + "\n";
  }
  EXPECT_EQ(tensors.size(), 1176u);
  EXPECT_EQ(format_parameter_list(tensors), expected);
}

}  // namespace
}  // namespace endoddc::io

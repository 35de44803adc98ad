#include "support/golden.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <sstream>
#include <vector>

#include "support/shared_paths.h"

namespace endoddc::test {

namespace {

std::string leaf_of(const std::string& name) {
  const auto dot = name.rfind('.');
  return dot == std::string::npos ? name : name.substr(dot + 1);
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// u in [0, 1) of element j of the tensor whose name hashes to h (splitmix64 finaliser).
double unit_uniform(uint64_t h, uint64_t j) {
  uint64_t z = h + j * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z = z ^ (z >> 31);
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

std::string index_string(int64_t flat, at::IntArrayRef shape) {
  std::vector<int64_t> index(shape.size());
  for (size_t d = shape.size(); d-- > 0;) {
    index[d] = flat % shape[d];
    flat /= shape[d];
  }
  std::ostringstream out;
  out << '[';
  for (size_t d = 0; d < index.size(); ++d) out << (d ? "," : "") << index[d];
  out << ']';
  return out.str();
}

}  // namespace

uint64_t fnv1a64(const std::string& utf8) {
  uint64_t h = 1469598103934665603ULL;
  for (const unsigned char b : utf8) {
    h ^= b;
    h *= 1099511628211ULL;
  }
  return h;
}

torch::Tensor golden_fill_value(const std::string& full_name, at::IntArrayRef shape) {
  auto out = torch::empty(shape, torch::TensorOptions().dtype(torch::kFloat32));
  const int64_t numel = out.numel();
  if (numel == 0) return out;
  const uint64_t h = fnv1a64(full_name);
  const std::string leaf = leaf_of(full_name);

  enum class Rule { kRunningVar, kRunningMean, kPosEmbed, kFanIn, kNormWeight, kBias };
  Rule rule = Rule::kBias;
  double scale = 0.0;
  if (leaf == "running_var") {
    rule = Rule::kRunningVar;
  } else if (leaf == "running_mean") {
    rule = Rule::kRunningMean;
  } else if (starts_with(leaf, "pos_embed")) {
    rule = Rule::kPosEmbed;
  } else if (shape.size() >= 2) {
    rule = Rule::kFanIn;
    const auto fan_in = static_cast<double>(numel / shape[0]);
    scale = std::sqrt(6.0 / fan_in);
  } else if (shape.size() == 1 && leaf == "weight") {
    rule = Rule::kNormWeight;
  }

  float* data = out.data_ptr<float>();
  for (int64_t j = 0; j < numel; ++j) {
    const double base = 2.0 * unit_uniform(h, static_cast<uint64_t>(j)) - 1.0;
    double value = 0.0;
    switch (rule) {
      case Rule::kRunningVar:
        value = 1.0 + 0.25 * (base + 1.0);
        break;
      case Rule::kRunningMean:
        value = 0.1 * base;
        break;
      case Rule::kPosEmbed:
        value = 0.02 * base;
        break;
      case Rule::kFanIn:
        value = base * scale;
        break;
      case Rule::kNormWeight:
        value = 1.0 + 0.1 * base;
        break;
      case Rule::kBias:
        value = 0.05 * base;
        break;
    }
    data[j] = static_cast<float>(value);
  }
  return out;
}

void golden_fill(torch::nn::Module& module, const std::string& prefix) {
  torch::NoGradGuard no_grad;
  const auto full_name = [&](const std::string& local) {
    return prefix.empty() ? local : prefix + "." + local;
  };
  for (auto& item : module.named_parameters(/*recurse=*/true)) {
    const std::string name = full_name(item.key());
    if (name == "prop_layer.offset_3x3") continue;
    item.value().copy_(golden_fill_value(name, item.value().sizes()));
  }
  for (auto& item : module.named_buffers(/*recurse=*/true)) {
    const std::string name = full_name(item.key());
    if (leaf_of(name) == "num_batches_tracked" || name == "prop_layer.offset_3x3") continue;
    item.value().copy_(golden_fill_value(name, item.value().sizes()));
  }
}

io::TensorFile load_golden(const std::string& file) {
  return io::read_safetensors(golden_path(file));
}

void expect_golden_close(const torch::Tensor& actual, const torch::Tensor& expected,
                         double tolerance, const std::string& what) {
  ASSERT_TRUE(actual.defined()) << what << ": actual tensor is undefined";
  ASSERT_TRUE(expected.defined()) << what << ": expected tensor is undefined";
  ASSERT_EQ(actual.sizes(), expected.sizes()) << what << ": shapes differ";
  const auto a = actual.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const auto e = expected.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  if (e.numel() == 0) return;

  const double max_expected = e.abs().max().item<double>();
  const double bound = tolerance * std::max(1.0, max_expected);
  // NaN anywhere in either tensor must fail: make such elements the largest error.
  auto error = (a - e).abs();
  error = torch::where(torch::isnan(error),
                       torch::full_like(error, std::numeric_limits<double>::infinity()), error);
  const int64_t worst = error.argmax().item<int64_t>();
  const double max_error = error.flatten()[worst].item<double>();
  if (max_error <= bound) {
    std::cout << "[golden] " << what << ": max error " << max_error << " <= bound " << bound
              << " (max|expected| " << max_expected << ")\n";
    return;
  }
  ADD_FAILURE() << what << ": max error " << max_error << " exceeds bound " << bound << " ("
                << tolerance << " * max(1, max|expected| = " << max_expected << ")) at "
                << index_string(worst, e.sizes()) << ": actual "
                << a.flatten()[worst].item<double>() << ", expected "
                << e.flatten()[worst].item<double>();
}

}  // namespace endoddc::test

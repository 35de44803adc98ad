// Golden-tensor support for the parity tests: the parameter-fill rule of shared/golden/README.md,
// loading of the golden files and the tolerance check.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "endoddc/io/safetensors.h"

namespace endoddc::test {

/// Tolerance of every golden output: max|actual − expected| <= kGoldenTolerance·max(1,
/// max|expected|).
inline constexpr double kGoldenTolerance = 1e-4;
/// Tolerance of the whole-model outputs downstream of the 20 DDIM steps (endoddc_full's
/// out.diffusion_depth, out.pred_before_spn, out.pred), which amplify float32 rounding.
inline constexpr double kDiffusionChainTolerance = 2e-3;

/// FNV-1a 64-bit hash of the bytes of `utf8` as the golden README defines it: offset basis
/// 1469598103934665603 (the README's value, which the golden files used; the standard FNV-1a basis
/// is 14695981039346656037), prime 1099511628211.
uint64_t fnv1a64(const std::string& utf8);

/// The value the golden files gave the tensor named `full_name` (its name in the whole model's
/// state_dict) of shape `shape`: float32, CPU, row-major, per the README's rule (splitmix-style
/// per-element hash, computed in double, scaled by the leaf of the name).
torch::Tensor golden_fill_value(const std::string& full_name, at::IntArrayRef shape);

/// Sets every parameter and buffer of `module` (recursively) to golden_fill_value of its full name,
/// `prefix + "." + local name` (the local name alone when `prefix` is empty), under NoGradGuard and
/// keeping each tensor's dtype and device. Leaves `num_batches_tracked` buffers and the tensor
/// named `prop_layer.offset_3x3` untouched, as the golden files did.
void golden_fill(torch::nn::Module& module, const std::string& prefix);

/// Reads golden_path(file) (throws io::TensorFileError when it is missing or malformed).
io::TensorFile load_golden(const std::string& file);

/// gtest EXPECT: shapes are equal and max|actual − expected| <= tolerance·max(1, max|expected|).
/// On failure it prints the max error, the bound and the index of the largest error with both
/// values; on success it prints the max error and the bound on one line. `what` names the tensor.
/// Both tensors may be of any floating dtype and device; the comparison runs in double on the CPU.
void expect_golden_close(const torch::Tensor& actual, const torch::Tensor& expected,
                         double tolerance, const std::string& what);

}  // namespace endoddc::test

// Linear beta schedule of the diffusion and the DDIM timestep sequence (NETWORK.md §6.3, §6.6).
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "endoddc/diffusion/diffusion_options.h"

namespace endoddc::diffusion {

/// The variance schedule beta_t, t = 0..T-1, and the cumulative products alpha_bar_t.
///
/// Numerics follow the reference bit for bit: betas are numpy-style `linspace` in float64
/// (`start + i * (end - start) / (T - 1)`, the last value set to `end`) cast to float32;
/// alpha_bar_t = prod_{s<=t} (1 - beta_s) with each factor `1 - beta_s` rounded in float32, the running
/// product kept in float64 (as libtorch's CPU cumprod does for float32) and every output rounded to
/// float32. alpha_bar_{-1} := 1 (the DDIM step that lands on x0).
/// The tensors live on the CPU in float32; they are constants (not parameters, not in the state_dict).
class NoiseSchedule {
 public:
  /// Throws std::invalid_argument unless train_timesteps >= 2 and 0 < beta_start < beta_end < 1.
  NoiseSchedule(int64_t train_timesteps, double beta_start, double beta_end);

  int64_t train_timesteps() const { return static_cast<int64_t>(alpha_bar_.size()); }
  /// [T] float32, CPU.
  const torch::Tensor& betas() const { return betas_; }
  /// [T] float32, CPU: alpha_bar_t for t = 0..T-1.
  const torch::Tensor& alphas_cumprod() const { return alphas_cumprod_; }
  /// alpha_bar_t (float32 value) for t in [-1, T-1]; alpha_bar(-1) == 1. Throws std::out_of_range.
  float alpha_bar(int64_t t) const;
  /// alpha_bar at integer timesteps `t` (int64, any shape, any device; values in [0, T-1], checked),
  /// returned with t's shape in `options` (dtype and device).
  torch::Tensor alpha_bar(const torch::Tensor& t, const torch::TensorOptions& options) const;

 private:
  std::vector<float> alpha_bar_;
  torch::Tensor betas_;
  torch::Tensor alphas_cumprod_;
};

/// The DDIM sampling timesteps in the order they are visited: with skip = T / S (integer division),
/// the sequence 0, skip, ..., < T reversed, e.g. 950, 900, ..., 50, 0 for T = 1000, S = 20.
/// Throws std::invalid_argument unless 1 <= sampling_steps <= train_timesteps.
std::vector<int64_t> ddim_timesteps(int64_t train_timesteps, int64_t sampling_steps);

/// The timesteps sampling visits in [0, range - 1], largest first:
///   kLeading:  as ddim_timesteps(range, sampling_steps) (the reference for range = T);
///   kTrailing: round(range - i * range / S) - 1 for i = 0..S-1, e.g. 999, 949, ..., 49 for range 1000,
///              S = 20; always exactly S steps, the first at range - 1.
/// Throws std::invalid_argument unless 1 <= sampling_steps <= range.
std::vector<int64_t> ddim_timesteps(int64_t range, int64_t sampling_steps, TimestepSpacing spacing);

/// The timesteps of `options` (spacing, steps and start step).
std::vector<int64_t> ddim_timesteps(const DiffusionOptions& options);

}  // namespace endoddc::diffusion

#include "endoddc/diffusion/noise_schedule.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace endoddc::diffusion {

NoiseSchedule::NoiseSchedule(int64_t train_timesteps, double beta_start, double beta_end) {
  if (train_timesteps < 2) {
    throw std::invalid_argument("NoiseSchedule: train_timesteps must be >= 2, got " +
                                std::to_string(train_timesteps));
  }
  if (!(beta_start > 0.0 && beta_start < beta_end && beta_end < 1.0)) {
    throw std::invalid_argument("NoiseSchedule: need 0 < beta_start < beta_end < 1");
  }
  std::vector<float> betas(static_cast<size_t>(train_timesteps));
  alpha_bar_.resize(betas.size());
  // numpy.linspace: i * step + start, with the end point stored exactly.
  const double step = (beta_end - beta_start) / static_cast<double>(train_timesteps - 1);
  for (int64_t i = 0; i < train_timesteps; ++i) {
    betas[i] = static_cast<float>(static_cast<double>(i) * step + beta_start);
  }
  betas.back() = static_cast<float>(beta_end);
  // The reference's `(1 - beta).cumprod()` on a float32 CPU tensor: float32 factors, float64 product.
  double product = 1.0;
  for (size_t i = 0; i < betas.size(); ++i) {
    const float factor = 1.0f - betas[i];
    product *= static_cast<double>(factor);
    alpha_bar_[i] = static_cast<float>(product);
  }
  const auto cpu_float = torch::TensorOptions().dtype(torch::kFloat32).device(torch::kCPU);
  betas_ = torch::from_blob(betas.data(), {train_timesteps}, cpu_float).clone();
  alphas_cumprod_ = torch::from_blob(alpha_bar_.data(), {train_timesteps}, cpu_float).clone();
}

float NoiseSchedule::alpha_bar(int64_t t) const {
  if (t == -1) return 1.0f;
  if (t < -1 || t >= train_timesteps()) {
    throw std::out_of_range("NoiseSchedule::alpha_bar: timestep " + std::to_string(t) +
                            " outside [-1, " + std::to_string(train_timesteps() - 1) + "]");
  }
  return alpha_bar_[static_cast<size_t>(t)];
}

torch::Tensor NoiseSchedule::alpha_bar(const torch::Tensor& t, const torch::TensorOptions& options) const {
  TORCH_CHECK(t.scalar_type() == torch::kLong, "alpha_bar: timesteps must be int64, got ", t.scalar_type());
  if (t.numel() > 0) {
    const auto lo = t.min().item<int64_t>();
    const auto hi = t.max().item<int64_t>();
    TORCH_CHECK(lo >= 0 && hi < train_timesteps(), "alpha_bar: timesteps must be in [0, ",
                train_timesteps() - 1, "], got [", lo, ", ", hi, "]");
  }
  const auto table = alphas_cumprod_.to(t.device());
  return table.index_select(0, t.reshape({-1})).reshape(t.sizes()).to(options);
}

std::vector<int64_t> ddim_timesteps(int64_t train_timesteps, int64_t sampling_steps) {
  if (sampling_steps < 1 || sampling_steps > train_timesteps) {
    throw std::invalid_argument("ddim_timesteps: sampling_steps must be in [1, train_timesteps], got " +
                                std::to_string(sampling_steps));
  }
  const int64_t skip = train_timesteps / sampling_steps;
  std::vector<int64_t> sequence;
  for (int64_t t = 0; t < train_timesteps; t += skip) sequence.push_back(t);
  return {sequence.rbegin(), sequence.rend()};
}

std::vector<int64_t> ddim_timesteps(int64_t range, int64_t sampling_steps, TimestepSpacing spacing) {
  if (spacing == TimestepSpacing::kLeading) return ddim_timesteps(range, sampling_steps);
  if (sampling_steps < 1 || sampling_steps > range) {
    throw std::invalid_argument("ddim_timesteps: sampling_steps must be in [1, " + std::to_string(range) + "], got " +
                                std::to_string(sampling_steps));
  }
  std::vector<int64_t> sequence;
  const double stride = static_cast<double>(range) / static_cast<double>(sampling_steps);
  for (int64_t i = 0; i < sampling_steps; ++i) {
    sequence.push_back(static_cast<int64_t>(std::llround(static_cast<double>(range) - stride * i)) - 1);
  }
  return sequence;
}

std::vector<int64_t> ddim_timesteps(const DiffusionOptions& options) {
  return ddim_timesteps(options.sampled_range(), options.sampling_steps, options.timestep_spacing);
}

}  // namespace endoddc::diffusion

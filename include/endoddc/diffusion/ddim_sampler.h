// Deterministic (and, for eta > 0, stochastic) DDIM sampling loop (NETWORK.md §6.6).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <torch/torch.h>

#include "endoddc/diffusion/noise_schedule.h"

namespace endoddc::diffusion {

/// eps = predictor(unet_input [B, C_cond + C_x, H, W], t [B] float timesteps) -> [B, C_x, H, W].
/// unet_input is cat([condition, x_t], 1), condition first (the reference's channel order).
using NoisePredictor = std::function<torch::Tensor(const torch::Tensor&, const torch::Tensor&)>;

/// DDIM over the timesteps of ddim_timesteps(T, sampling_steps) (or a given sequence): for each (t, t') with t' the next
/// (smaller) timestep and alpha_bar_{-1} = 1,
///   eps = predictor(cat([condition, x]), t);  x0 = (x - sqrt(1 - a_t) eps) / sqrt(a_t)  (no clipping)
///   c1 = eta sqrt((1 - a_t / a_t') (1 - a_t') / (1 - a_t));  c2 = sqrt(1 - a_t' - c1^2)
///   x <- sqrt(a_t') x0 + c1 z + c2 eps,  z ~ N(0, I)
/// The last step lands on t' = -1 and returns x0. Coefficients are float32 values as in the reference.
/// Differentiable end to end (nothing is detached).
class DdimSampler {
 public:
  /// Throws std::invalid_argument for eta < 0 or sampling_steps outside [1, T].
  DdimSampler(NoiseSchedule schedule, int64_t sampling_steps, double eta);
  /// Visits `timesteps` (strictly decreasing, within the schedule; the last step lands on x0).
  /// Throws std::invalid_argument otherwise.
  DdimSampler(NoiseSchedule schedule, std::vector<int64_t> timesteps, double eta);

  /// condition [B, C_cond, H, W] and x_T [B, C_x, H, W], same dtype and device -> x0 [B, C_x, H, W].
  /// `generator` (a CPU generator, see seeded_noise.h) supplies z; it is required when eta > 0 and not
  /// touched when eta == 0 (TORCH_CHECK).
  torch::Tensor sample(const NoisePredictor& predictor, const torch::Tensor& condition, const torch::Tensor& x_T,
                       torch::Generator* generator = nullptr) const;

  const NoiseSchedule& schedule() const { return schedule_; }
  /// The visited timesteps, largest first (950, ..., 0 for T = 1000, S = 20).
  const std::vector<int64_t>& timesteps() const { return timesteps_; }
  double eta() const { return eta_; }

 private:
  NoiseSchedule schedule_;
  std::vector<int64_t> timesteps_;
  double eta_;
};

}  // namespace endoddc::diffusion

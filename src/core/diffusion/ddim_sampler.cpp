#include "endoddc/diffusion/ddim_sampler.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "endoddc/diffusion/seeded_noise.h"

namespace endoddc::diffusion {

DdimSampler::DdimSampler(NoiseSchedule schedule, int64_t sampling_steps, double eta)
    : DdimSampler(schedule, ddim_timesteps(schedule.train_timesteps(), sampling_steps), eta) {}

DdimSampler::DdimSampler(NoiseSchedule schedule, std::vector<int64_t> timesteps, double eta)
    : schedule_(std::move(schedule)), timesteps_(std::move(timesteps)), eta_(eta) {
  if (!(eta >= 0.0)) throw std::invalid_argument("DdimSampler: eta must be >= 0");
  if (timesteps_.empty()) throw std::invalid_argument("DdimSampler: no timesteps to visit");
  for (size_t i = 0; i < timesteps_.size(); ++i) {
    const bool inside = timesteps_[i] >= 0 && timesteps_[i] < schedule_.train_timesteps();
    const bool decreasing = i == 0 || timesteps_[i] < timesteps_[i - 1];
    if (!inside || !decreasing) {
      throw std::invalid_argument("DdimSampler: timesteps must decrease strictly within [0, " +
                                  std::to_string(schedule_.train_timesteps() - 1) + "]");
    }
  }
}

torch::Tensor DdimSampler::sample(const NoisePredictor& predictor, const torch::Tensor& condition,
                                  const torch::Tensor& x_T, torch::Generator* generator) const {
  TORCH_CHECK(condition.dim() == 4 && x_T.dim() == 4, "DdimSampler: condition and x_T must be 4-D, got ",
              condition.sizes(), " and ", x_T.sizes());
  TORCH_CHECK(condition.size(0) == x_T.size(0) && condition.size(2) == x_T.size(2) &&
                  condition.size(3) == x_T.size(3),
              "DdimSampler: condition ", condition.sizes(), " and x_T ", x_T.sizes(),
              " must share batch and spatial size");
  TORCH_CHECK(eta_ == 0.0 || generator != nullptr, "DdimSampler: eta > 0 needs a generator for its noise");
  const int64_t batch = x_T.size(0);
  // The reference evaluates every coefficient on float32 tensors; float arithmetic reproduces that.
  const auto eta = static_cast<float>(eta_);
  auto x = x_T;
  for (size_t i = 0; i < timesteps_.size(); ++i) {
    const int64_t t = timesteps_[i];
    const int64_t t_next = i + 1 < timesteps_.size() ? timesteps_[i + 1] : -1;
    const float a = schedule_.alpha_bar(t);
    const float a_next = schedule_.alpha_bar(t_next);
    // Timesteps stay float32 whatever x's dtype (bf16 would round 950 to 952).
    const auto t_batch = torch::full({batch}, static_cast<double>(t), x.options().dtype(torch::kFloat));  // [B]
    const auto eps = predictor(torch::cat({condition, x}, 1), t_batch);           // [B, C_x, H, W]
    TORCH_CHECK(eps.sizes() == x.sizes(), "DdimSampler: predictor returned ", eps.sizes(), " for x of ",
                x.sizes());
    const auto x0 = (x - eps * std::sqrt(1.0f - a)) / std::sqrt(a);
    const float c1 = eta * std::sqrt((1.0f - a / a_next) * (1.0f - a_next) / (1.0f - a));
    const float c2 = std::sqrt((1.0f - a_next) - c1 * c1);
    auto next = x0 * std::sqrt(a_next);
    if (c1 != 0.0f) next = next + seeded_standard_normal(x.sizes(), *generator, x.options()) * c1;
    x = next + eps * c2;
  }
  return x;
}

}  // namespace endoddc::diffusion

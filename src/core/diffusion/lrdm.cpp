#include "endoddc/diffusion/lrdm.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "endoddc/diffusion/seeded_noise.h"

namespace endoddc::diffusion {
namespace {

int64_t checked_hidden_dim(int64_t hidden_dim) {
  if (hidden_dim < 1) throw std::invalid_argument("Lrdm: hidden_dim must be >= 1, got " + std::to_string(hidden_dim));
  return hidden_dim;
}

// The first draw of a sample: x_T's noise on the UNet grid.
torch::Tensor draw_initial_noise(int64_t batch, const UnetGrid& grid, torch::Generator& generator,
                                 const torch::TensorOptions& options) {
  return seeded_standard_normal({batch, 1, grid.height(), grid.width()}, generator, options);
}

}  // namespace

torch::Tensor LrdmImpl::seeded_initial_noise(int64_t batch, int64_t height, int64_t width, uint64_t seed,
                                             const torch::TensorOptions& options) const {
  auto generator = make_cpu_generator(seed);
  return draw_initial_noise(batch, unet_grid(height, width), generator, options);
}

LrdmImpl::LrdmImpl(const diffusion::DiffusionOptions& options, int64_t hidden_dim)
    : options_(options),
      hidden_dim_(checked_hidden_dim(hidden_dim)),
      sampler_(NoiseSchedule(options.train_timesteps, options.beta_start, options.beta_end), ddim_timesteps(options),
               options.eta) {
  if (!(options.quantile_low >= 0.0 && options.quantile_low < options.quantile_high && options.quantile_high <= 1.0)) {
    throw std::invalid_argument("Lrdm: quantiles must satisfy 0 <= low < high <= 1");
  }
  unet_ = register_module("Unet", DiffusionUnet(options.unet, /*in_channels=*/2, /*out_channels=*/1));
  conv1x1_ = register_module("conv1x1", torch::nn::Conv2d(torch::nn::Conv2dOptions(hidden_dim, 1, 1).bias(true)));
  // Fail at construction, not at the first forward, for an official grid the UNet cannot take.
  (void)unet_grid(1, 1);
}

void LrdmImpl::set_sampling(int64_t sampling_steps, diffusion::TimestepSpacing spacing, int64_t start_step) {
  auto changed = options_;
  changed.sampling_steps = sampling_steps;
  changed.timestep_spacing = spacing;
  changed.start_step = start_step;
  changed.validate();
  sampler_ = DdimSampler(sampler_.schedule(), ddim_timesteps(changed), changed.eta);
  options_ = changed;
}

UnetGrid LrdmImpl::unet_grid(int64_t height, int64_t width) const {
  return UnetGrid(options_.grid, height, width, unet_->size_multiple(), options_.official_grid_height,
                  options_.official_grid_width);
}

void LrdmImpl::check_inputs(const torch::Tensor& init_depth, const torch::Tensor& hidden) const {
  TORCH_CHECK(init_depth.dim() == 4 && init_depth.size(1) == 1, "Lrdm: init_depth must be [B, 1, h, w], got ",
              init_depth.sizes());
  TORCH_CHECK(init_depth.is_floating_point(), "Lrdm: init_depth must be floating point");
  TORCH_CHECK(hidden.dim() == 4 && hidden.size(1) == hidden_dim_ && hidden.size(0) == init_depth.size(0) &&
                  hidden.size(2) == init_depth.size(2) && hidden.size(3) == init_depth.size(3),
              "Lrdm: hidden must be [B, ", hidden_dim_, ", h, w] matching init_depth ", init_depth.sizes(), ", got ",
              hidden.sizes());
  TORCH_CHECK(hidden.device() == init_depth.device() && hidden.scalar_type() == init_depth.scalar_type(),
              "Lrdm: hidden and init_depth must share device and dtype");
}

torch::Tensor LrdmImpl::condition(const torch::Tensor& init_depth, const torch::Tensor& hidden) {
  check_inputs(init_depth, hidden);
  if (options_.condition == diffusion::DiffusionCondition::kNone) return torch::zeros_like(init_depth);
  const auto projected = conv1x1_->forward(hidden);  // [B, 1, h, w]
  return normalize(projected, quantile_range(projected, options_.quantile_low, options_.quantile_high,
                                             options_.quantile_scope));
}

torch::Tensor LrdmImpl::sample(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                               const c10::optional<torch::Tensor>& initial_noise, uint64_t seed) {
  auto generator = make_cpu_generator(seed);
  return sample(init_depth, hidden, initial_noise, generator);
}

torch::Tensor LrdmImpl::sample(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                               const c10::optional<torch::Tensor>& initial_noise, torch::Generator& generator) {
  const auto condition_n = condition(init_depth, hidden);  // [B, 1, h, w]
  const auto depth_range =
      quantile_range(init_depth, options_.quantile_low, options_.quantile_high, options_.quantile_scope);
  const int64_t batch = init_depth.size(0);
  const auto grid = unet_grid(init_depth.size(2), init_depth.size(3));
  const auto condition_grid = grid.to_grid(condition_n);  // [B, 1, Hg, Wg]

  torch::Tensor noise;  // [B, 1, Hg, Wg]
  if (initial_noise.has_value()) {
    noise = initial_noise->to(init_depth.options());
    TORCH_CHECK(noise.dim() == 4 && noise.size(0) == batch && noise.size(1) == 1,
                "Lrdm::sample: initial noise must be [", batch, ", 1, H, W], got ", noise.sizes());
    const bool on_grid = noise.size(2) == grid.height() && noise.size(3) == grid.width();
    const bool native_size = noise.size(2) == grid.native_height() && noise.size(3) == grid.native_width();
    if (!on_grid && native_size && grid.policy() == diffusion::DiffusionGrid::kNative) noise = grid.to_grid(noise);
    TORCH_CHECK(on_grid || (native_size && grid.policy() == diffusion::DiffusionGrid::kNative),
                "Lrdm::sample: initial noise must be on the UNet grid [", batch, ", 1, ", grid.height(), ", ",
                grid.width(), "]", grid.policy() == diffusion::DiffusionGrid::kNative ? " or the native grid" : "",
                ", got ", initial_noise->sizes());
  } else {
    noise = draw_initial_noise(batch, grid, generator, init_depth.options());
  }

  torch::Tensor x_T = noise;
  if (options_.init == diffusion::DiffusionInit::kCoarseDepth) {
    const float a = sampler_.schedule().alpha_bar(sampler_.timesteps().front());
    const auto coarse_grid = grid.to_grid(normalize(init_depth, depth_range));
    x_T = coarse_grid * std::sqrt(a) + noise * std::sqrt(1.0f - a);
  }

  auto predictor = [this](const torch::Tensor& unet_input, const torch::Tensor& t) {
    return unet_->forward(unet_input, t);
  };
  const auto x0_grid = sampler_.sample(predictor, condition_grid, x_T, &generator);  // [B, 1, Hg, Wg]
  return denormalize(grid.to_native(x0_grid), depth_range);
}

NoisePrediction LrdmImpl::predict_noise(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                                        uint64_t seed) {
  auto generator = make_cpu_generator(seed);
  return predict_noise(init_depth, hidden, generator);
}

NoisePrediction LrdmImpl::predict_noise(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                                        torch::Generator& generator) {
  const auto condition_n = condition(init_depth, hidden);  // [B, 1, h, w]
  const auto depth_range =
      quantile_range(init_depth, options_.quantile_low, options_.quantile_high, options_.quantile_scope);
  const int64_t batch = init_depth.size(0);
  const int64_t steps = sampler_.schedule().train_timesteps();
  const auto grid = unet_grid(init_depth.size(2), init_depth.size(3));

  const auto drawn = seeded_randint(0, steps, batch / 2 + 1, generator);
  const auto timesteps = torch::cat({drawn, steps - 1 - drawn}).slice(0, 0, batch);  // [B], CPU int64
  const auto a = sampler_.schedule().alpha_bar(timesteps, init_depth.options()).reshape({batch, 1, 1, 1});
  const auto t_float = timesteps.to(init_depth.options().dtype(torch::kFloat));  // exact integers
  const auto x0 = normalize(init_depth, depth_range);  // [B, 1, h, w]

  NoisePrediction out;
  out.timesteps = timesteps;
  if (grid.policy() == diffusion::DiffusionGrid::kOfficial) {
    const auto e = seeded_standard_normal(init_depth.sizes(), generator, init_depth.options());
    const auto x_t = x0 * a.sqrt() + e * (1.0 - a).sqrt();
    const auto eps = unet_->forward(torch::cat({grid.to_grid(condition_n), grid.to_grid(x_t)}, 1), t_float);
    out.predicted = grid.to_native(eps);
    out.target = e;
  } else {
    const auto e = seeded_standard_normal({batch, 1, grid.height(), grid.width()}, generator, init_depth.options());
    const auto x_t = grid.to_grid(x0) * a.sqrt() + e * (1.0 - a).sqrt();
    const auto eps = unet_->forward(torch::cat({grid.to_grid(condition_n), x_t}, 1), t_float);
    out.predicted = grid.to_native(eps);
    out.target = grid.to_native(e);
  }
  return out;
}

}  // namespace endoddc::diffusion

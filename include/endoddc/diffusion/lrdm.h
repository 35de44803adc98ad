// The conditional diffusion refinement of EndoDDC (`lrdm`, NETWORK.md §6 and §9.2).
#pragma once

#include <cstdint>

#include <c10/util/Optional.h>
#include <torch/torch.h>

#include "endoddc/diffusion/ddim_sampler.h"
#include "endoddc/diffusion/diffusion_unet.h"
#include "endoddc/diffusion/quantile_normalization.h"
#include "endoddc/diffusion/unet_grid.h"
#include "endoddc/diffusion/diffusion_options.h"

namespace endoddc::diffusion {

/// One training noise prediction (NETWORK.md §6.5): the loss is MSE(predicted, target).
struct NoisePrediction {
  torch::Tensor predicted;  ///< eps_hat on the native grid [B, 1, h, w]
  torch::Tensor target;     ///< the noise e that made x_t [B, 1, h, w]
  torch::Tensor timesteps;  ///< the drawn t [B], int64, CPU
};

/// `lrdm`: `Unet` (DiffusionUnet, in 2 = [condition, x_t], out 1) and `conv1x1` (hidden_dim -> 1,
/// bias), registered in that order, so `named_parameters()` reads `Unet.*` then `conv1x1.*` as in the
/// reference. All tensors keep the inputs' dtype and device; everything is differentiable (the
/// sampler's 20 UNet calls included); seeded noise is drawn on the CPU (seeded_noise.h) so a seed gives
/// the same sample on every device.
///
/// Depth units: whatever init_depth is in (mm for the linear format, log-mm for exp); the result is in
/// the same units, scaled by init_depth's quantiles (DiffusionOptions::quantile_low/high).
class LrdmImpl : public torch::nn::Module {
 public:
  /// Throws std::invalid_argument for inconsistent options (see DiffusionUnet, NoiseSchedule,
  /// DdimSampler, UnetGrid) or hidden_dim < 1.
  LrdmImpl(const diffusion::DiffusionOptions& options, int64_t hidden_dim);

  /// The refined depth [B, 1, h, w] from
  ///   init_depth [B, 1, h, w]   the backbone's coarse depth (quantile source, and x0 for kCoarseDepth),
  ///   hidden     [B, hidden_dim, h, w]  the depth-GRU hidden state (ignored for kNone),
  ///   initial_noise  optional standard-normal draw replacing the seeded one: with DiffusionInit::kNoise
  ///              it is x_T, with kCoarseDepth the noise that forward-diffuses the coarse depth to the
  ///              first step. Shape [B, 1, grid_h, grid_w] (the UNet grid, see unet_grid()); the native
  ///              grid also takes [B, 1, h, w] and replicate-pads it like the condition;
  ///   seed       seeds a CPU generator for every random draw (x_T noise first, then the eta > 0 steps).
  /// Steps: c = conv1x1(hidden) (zeros for kNone), c_n = normalize(c, its own quantiles) (for kNone the
  /// condition stays all zero); (d2, d98) = quantiles of init_depth on the native grid; c_n and x_T on
  /// the UNet grid (official: nearest resize; native: replicate pad); x_T = noise (kNoise) or
  /// sqrt(a_t1) normalize(init_depth) + sqrt(1 - a_t1) noise (kCoarseDepth, t1 = first DDIM step);
  /// DDIM; back to h x w (nearest resize or crop); denormalize with (d2, d98).
  /// TORCH_CHECK on shapes, dtypes and devices.
  torch::Tensor sample(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                       const c10::optional<torch::Tensor>& initial_noise, uint64_t seed);
  /// The noise sample(init_depth, hidden, {}, seed) draws first for a native h x w map: [B, 1, grid_h,
  /// grid_w] on the UNet grid. Passed back as initial_noise it reproduces that call exactly, and with
  /// eta = 0 it is the only draw, so a caller can hold it fixed (a CUDA graph's static noise).
  torch::Tensor seeded_initial_noise(int64_t batch, int64_t height, int64_t width, uint64_t seed,
                                     const torch::TensorOptions& options) const;
  /// The same with a caller-owned CPU generator (advanced by the draws).
  torch::Tensor sample(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                       const c10::optional<torch::Tensor>& initial_noise, torch::Generator& generator);

  /// The training noise pass: t = antithetic pairs (floor(B/2)+1 uniform draws in [0, T-1], then
  /// T-1-t, first B kept); x_t = sqrt(a_t) normalize(init_depth, its quantiles) + sqrt(1 - a_t) e;
  /// eps_hat = Unet(cat([c_n, x_t]) on the UNet grid, t). Official grid: e is drawn on the native grid,
  /// x_t and c_n are nearest-resized to the grid and eps_hat nearest-resized back (the reference,
  /// including its pixel misalignment); native grid: e is drawn on the padded grid, x0 and c_n are
  /// replicate-padded, and predicted/target are cropped to the unpadded region.
  /// Draw order from the generator: t, then e.
  NoisePrediction predict_noise(const torch::Tensor& init_depth, const torch::Tensor& hidden,
                                torch::Generator& generator);
  NoisePrediction predict_noise(const torch::Tensor& init_depth, const torch::Tensor& hidden, uint64_t seed);

  /// The grid the UNet runs on for a native h x w map.
  UnetGrid unet_grid(int64_t height, int64_t width) const;
  /// The normalised condition c_n [B, 1, h, w] on the native grid (zeros like init_depth for kNone).
  torch::Tensor condition(const torch::Tensor& init_depth, const torch::Tensor& hidden);

  /// Switches the inference schedule (no parameter changes: the UNet is trained on every timestep).
  /// Throws std::invalid_argument, leaving the schedule as it was, for a combination that
  /// DiffusionOptions::validate rejects.
  void set_sampling(int64_t sampling_steps, diffusion::TimestepSpacing spacing, int64_t start_step);

  const diffusion::DiffusionOptions& options() const { return options_; }
  const DdimSampler& sampler() const { return sampler_; }
  DiffusionUnet& unet() { return unet_; }

 private:
  void check_inputs(const torch::Tensor& init_depth, const torch::Tensor& hidden) const;

  diffusion::DiffusionOptions options_;
  int64_t hidden_dim_;
  DdimSampler sampler_;
  DiffusionUnet unet_{nullptr};
  torch::nn::Conv2d conv1x1_{nullptr};
};
TORCH_MODULE(Lrdm);

}  // namespace endoddc::diffusion

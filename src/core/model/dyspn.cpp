#include "endoddc/model/dyspn.h"

#include "endoddc/common/autocast_state.h"

namespace endoddc::model {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

DyspnImpl::DyspnImpl(const SpnOptions& options) : options_(options) {
  TORCH_CHECK(options.neighbors == 5, "Dyspn supports 5 neighbours, got ", options.neighbors);
  const int64_t channels = options.iterations * options.neighbors;
  // Registration order follows the reference state_dict: offset_3x3 before the convolution.
  offset_3x3_ = register_parameter(
      "offset_3x3", torch::tensor({0.f, -1.f, -1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 1.f}).view({5, 1, 1, 2}),
      /*requires_grad=*/false);
  conv_offset_aff_ = register_module("conv_offset_aff",
                                     nn::Conv2d(nn::Conv2dOptions(channels, 3 * channels, 3).padding(1)));
  // Zero-initialised: untrained, the propagation is a plain 5-tap cross average.
  torch::NoGradGuard no_grad;
  conv_offset_aff_->weight.zero_();
  conv_offset_aff_->bias.zero_();
}

torch::Tensor DyspnImpl::forward(const torch::Tensor& depth, const torch::Tensor& guide,
                                 const torch::Tensor& sparse_depth, const torch::Tensor& confidence) {
  const int64_t batch = depth.size(0), height = depth.size(2), width = depth.size(3);
  const int64_t iterations = options_.iterations, taps = options_.neighbors;
  TORCH_CHECK(depth.dim() == 4 && depth.size(1) == 1, "Dyspn: depth must be [B,1,H,W], got ", depth.sizes());
  TORCH_CHECK(guide.dim() == 4 && guide.size(1) == iterations * taps && guide.size(2) == height &&
                  guide.size(3) == width,
              "Dyspn: guide must be [B,", iterations * taps, ",H,W], got ", guide.sizes());
  TORCH_CHECK(sparse_depth.sizes() == depth.sizes() && confidence.sizes() == depth.sizes(),
              "Dyspn: sparse depth and confidence must match depth ", depth.sizes());

  // The convolution runs in the model's dtype; sampling positions and the propagation need float32.
  const auto offset_aff = conv_offset_aff_->forward(guide).to(torch::kFloat);
  // Offsets: channel i*2*taps + j*2 + n, n = 0 is Δy and n = 1 is Δx (deformable-conv order).
  const auto offsets = offset_aff.narrow(1, 0, 2 * iterations * taps)
                           .view({batch, iterations, taps, 2, height, width});
  const auto affinity = torch::softmax(
      offset_aff.narrow(1, 2 * iterations * taps, iterations * taps).view({batch, iterations, taps, height, width}),
      2);

  const auto opts = offsets.options();
  const auto xs = torch::arange(width, opts).view({1, 1, 1, 1, width});
  const auto ys = torch::arange(height, opts).view({1, 1, 1, height, 1});
  const auto base_x = offset_3x3_.select(3, 0).view({1, 1, taps, 1, 1}).to(opts);
  const auto base_y = offset_3x3_.select(3, 1).view({1, 1, taps, 1, 1}).to(opts);
  // Normalised grid_sample coordinates (align_corners = false: pixel centres at (2p+1)/size - 1).
  const auto grid_x = (2 * (xs + base_x + offsets.select(3, 1)) + 1) / width - 1;
  const auto grid_y = (2 * (ys + base_y + offsets.select(3, 0)) + 1) / height - 1;
  const auto grid = torch::stack({grid_x, grid_y}, -1);  // [B,iter,taps,H,W,2]

  const auto sparse = sparse_depth.to(torch::kFloat);
  // κ is non-zero only at sparse samples (sign, as the reference).
  const auto kappa = torch::sigmoid(confidence.to(torch::kFloat)) * torch::sign(sparse);
  const auto grid_options =
      F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(false);

  auto x = depth.to(torch::kFloat);
  for (int64_t i = 0; i < iterations; ++i) {
    torch::Tensor propagated;
    for (int64_t j = 0; j < taps; ++j) {
      const auto tap = F::grid_sample(x, grid.select(1, i).select(1, j), grid_options) *
                       affinity.select(1, i).narrow(1, j, 1);
      propagated = propagated.defined() ? propagated + tap : tap;
    }
    x = (1 - kappa) * propagated + kappa * sparse;
  }
  return x;
}

}  // namespace endoddc::model

#include "endoddc/model/endoddc.h"

#include "endoddc/model/convex_upsample.h"

namespace endoddc::model {

namespace {
// D̃ = D − mean_{C,H,W}(D): the GRUs see depth relative to its per-sample mean.
torch::Tensor whiten(const torch::Tensor& depth) { return depth - depth.mean({1, 2, 3}, /*keepdim=*/true); }

struct GruState {
  torch::Tensor hidden;   // [B,hidden,h,w] = tanh(context[:hidden])
  torch::Tensor context;  // [B,context,h,w] = relu(context[hidden:]), constant over iterations
};

GruState split_context(const torch::Tensor& context, int64_t hidden_dim, int64_t context_dim) {
  return {torch::tanh(context.narrow(1, 0, hidden_dim)), torch::relu(context.narrow(1, hidden_dim, context_dim))};
}
}  // namespace

EndoDdcImpl::EndoDdcImpl(const ModelOptions& options) : options_(options) {
  options_.validate();
  // Registration order = the reference state_dict order (prop_layer before the update blocks).
  backbone_ = register_module("backbone", Backbone(options_));
  prop_layer_ = register_module("prop_layer", Dyspn(options_.spn));
  update_block_ = register_module("update_block", GradientUpdateBlock(options_, kGruDownsampleRate));
  update_depth_ = register_module("update_depth", DepthUpdateBlock(options_, kGruDownsampleRate));
  lrdm_ = register_module("lrdm", diffusion::Lrdm(options_.diffusion, options_.hidden_dim));
}

void EndoDdcImpl::check_inputs(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm) const {
  TORCH_CHECK(rgb.dim() == 4 && rgb.size(1) == 3, "EndoDdc: rgb must be [B,3,H,W], got ", rgb.sizes());
  TORCH_CHECK(sparse_depth_mm.dim() == 4 && sparse_depth_mm.size(1) == 1 &&
                  sparse_depth_mm.size(0) == rgb.size(0) && sparse_depth_mm.size(2) == rgb.size(2) &&
                  sparse_depth_mm.size(3) == rgb.size(3),
              "EndoDdc: sparse depth must be [B,1,H,W] matching rgb ", rgb.sizes(), ", got ",
              sparse_depth_mm.sizes());
  TORCH_CHECK(rgb.size(2) % kGruDownsampleRate == 0 && rgb.size(3) % kGruDownsampleRate == 0,
              "EndoDdc: H and W must be multiples of ", kGruDownsampleRate, ", got ", rgb.size(2), "x",
              rgb.size(3));
  TORCH_CHECK(rgb.size(2) >= 32 && rgb.size(3) >= 32, "EndoDdc: H and W must be at least 32, got ",
              rgb.size(2), "x", rgb.size(3));
}

torch::Tensor EndoDdcImpl::to_output_depth(const torch::Tensor& network_depth) const {
  return options_.depth_format == DepthFormat::kExp ? torch::exp(network_depth) : network_depth;
}

InferenceOutput EndoDdcImpl::infer(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                                   const ForwardOptions& forward) {
  check_inputs(rgb, sparse_depth_mm);
  c10::InferenceMode inference_mode;
  auto* observer = forward.observer;
  InferenceOutput out;

  BackboneOutput features;
  {
    ScopedStage stage(observer, Stage::kBackbone);
    features = backbone_->forward(rgb, sparse_depth_mm);
  }
  out.init_depth = features.init_depth;

  torch::Tensor depth;    // [B,1,h,w] network units
  torch::Tensor up_mask;  // [B,144,h,w]
  torch::Tensor hidden;
  {
    ScopedStage stage(observer, Stage::kGru);
    auto state = split_context(features.context, options_.hidden_dim, options_.context_dim);
    hidden = state.hidden;
    depth = torch::zeros_like(features.init_depth);
    for (int64_t k = 0; k < options_.gru_iters; ++k) {
      const bool last = k + 1 == options_.gru_iters;
      // Only the last iteration's mask reaches the output; with diffusion its depth update does not.
      const bool need_delta = !last || !options_.use_diffusion || forward.keep_last_gru_depth;
      auto step = update_depth_->forward(hidden, state.context, whiten(depth), /*with_mask=*/last, need_delta);
      hidden = step.hidden;
      if (need_delta) depth = depth + step.delta_depth;
      if (last) up_mask = step.up_mask;
    }
    if (!options_.use_diffusion || forward.keep_last_gru_depth) out.gru_depth = depth;
  }
  if (options_.use_diffusion) {
    ScopedStage stage(observer, Stage::kDiffusion);
    out.diffusion_depth = lrdm_->sample(features.init_depth, hidden, forward.x_T, forward.seed.value_or(options_.seed));
    depth = out.diffusion_depth;
  }
  {
    ScopedStage stage(observer, Stage::kUpsample);
    out.depth_before_spn_mm = to_output_depth(convex_upsample(depth, up_mask, kGruDownsampleRate));
  }
  {
    ScopedStage stage(observer, Stage::kSpn);
    out.depth_mm = prop_layer_->forward(out.depth_before_spn_mm, features.spn_guide, sparse_depth_mm,
                                        features.spn_conf);
  }
  return out;
}

TrainingOutput EndoDdcImpl::forward_train(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                                          const ForwardOptions& forward) {
  check_inputs(rgb, sparse_depth_mm);
  const uint64_t seed = forward.seed.value_or(options_.seed);
  TrainingOutput out;
  const auto features = backbone_->forward(rgb, sparse_depth_mm);
  out.init_depth = features.init_depth;
  auto state = split_context(features.context, options_.hidden_dim, options_.context_dim);
  torch::Tensor hidden_grad = state.hidden, hidden_depth = state.hidden;
  auto depth = torch::zeros_like(features.init_depth);                   // [B,1,h,w]
  auto depth_grad = torch::zeros_like(features.init_depth).repeat({1, 2, 1, 1});  // [B,2,h,w]

  for (int64_t k = 0; k < options_.gru_iters; ++k) {
    // Gradients cross iterations only through the hidden states, as in the reference.
    depth = depth.detach();
    depth_grad = depth_grad.detach();
    const auto whitened = whiten(depth);

    auto grad_step = update_block_->forward(hidden_grad, state.context, whitened, depth_grad, /*with_mask=*/false);
    hidden_grad = grad_step.hidden;
    depth_grad = torch::clamp(depth_grad + grad_step.delta_depth_grad, -options_.grad_clamp, options_.grad_clamp);
    out.depth_grad.push_back(depth_grad);

    auto depth_step = update_depth_->forward(hidden_depth, state.context, whitened);
    hidden_depth = depth_step.hidden;
    depth = depth + depth_step.delta_depth;
    if (k + 1 == options_.gru_iters && options_.use_diffusion) {
      const auto noise = lrdm_->predict_noise(features.init_depth, hidden_depth, seed);
      out.noise_predicted = noise.predicted;
      out.noise_target = noise.target;
      // A different stream from the noise pass, so the sampler's noise is independent of its target.
      depth = lrdm_->sample(features.init_depth, hidden_depth, forward.x_T, seed + 1);
    }
    const auto up = to_output_depth(convex_upsample(depth, depth_step.up_mask, kGruDownsampleRate));
    out.depth_before_spn_mm.push_back(up);
    out.depth_mm.push_back(prop_layer_->forward(up, features.spn_guide, sparse_depth_mm, features.spn_conf));
  }
  return out;
}

}  // namespace endoddc::model

#include "endoddc/model/endoddc.h"

#include "endoddc/diffusion/seeded_noise.h"
#include "endoddc/model/convex_upsample.h"
#include "endoddc/model/prefill.h"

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

// Streams of derive_seed: the training noise pass draws independently of the sampler, and the
// training stream's per-call seeds are independent of the inference seed.
constexpr uint64_t kNoisePassStream = 1;
constexpr uint64_t kTrainingStream = 2;
}  // namespace

// What one run of the loop produces; infer and forward_train copy out their part.
struct EndoDdcImpl::Pass {
  TrainingOutput train;  // per-iteration lists filled only for the full graph
  torch::Tensor depth_mm, depth_before_spn_mm, gru_depth;
};

EndoDdcImpl::EndoDdcImpl(const ModelOptions& options) : options_(options) {
  options_.validate();
  // Registration order = the reference state_dict order (prop_layer before the update blocks).
  backbone_ = register_module("backbone", Backbone(options_));
  prop_layer_ = register_module("prop_layer", Dyspn(options_.spn));
  update_block_ = register_module("update_block", GradientUpdateBlock(options_, kGruDownsampleRate));
  update_depth_ = register_module("update_depth", DepthUpdateBlock(options_, kGruDownsampleRate));
  lrdm_ = register_module("lrdm", diffusion::Lrdm(options_.diffusion, options_.hidden_dim));
}

void EndoDdcImpl::set_diffusion_sampling(int64_t sampling_steps, diffusion::TimestepSpacing spacing,
                                         int64_t start_step) {
  lrdm_->set_sampling(sampling_steps, spacing, start_step);
  options_.diffusion = lrdm_->options();
}

torch::Tensor EndoDdcImpl::diffusion_noise(int64_t batch, int64_t height, int64_t width,
                                           const torch::TensorOptions& options) const {
  TORCH_CHECK(options_.use_diffusion, "EndoDdc::diffusion_noise: this model has no diffusion");
  return lrdm_->seeded_initial_noise(batch, height / kGruDownsampleRate, width / kGruDownsampleRate, options_.seed,
                                     options);
}

torch::Tensor EndoDdcImpl::to_output_depth(const torch::Tensor& network_depth) const {
  return options_.depth_format == DepthFormat::kExp ? torch::exp(network_depth) : network_depth;
}

void EndoDdcImpl::run(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm, const ForwardOptions& forward,
                      bool full_graph, Pass& pass) {
  auto* observer = forward.observer;
  // The seed of this call: a training step draws fresh noise; evaluation draws what infer draws.
  const bool training_step = full_graph && is_training();
  uint64_t seed = forward.seed.value_or(options_.seed);
  if (training_step && !forward.seed) seed = diffusion::derive_seed(options_.seed ^ kTrainingStream, training_calls_++);
  pass.train.diffusion_seed = seed;

  BackboneOutput features;
  {
    ScopedStage stage(observer, Stage::kBackbone);
    features = backbone_->forward(rgb, prefill_depth(sparse_depth_mm, options_.prefill));
  }
  pass.train.init_depth = features.init_depth;
  const auto state = split_context(features.context, options_.hidden_dim, options_.context_dim);
  torch::Tensor hidden_grad = state.hidden, hidden_depth = state.hidden;
  auto depth = torch::zeros_like(features.init_depth);  // [B,1,h,w] network units
  torch::Tensor depth_grad;                              // [B,2,h,w], full graph only
  if (full_graph) depth_grad = torch::zeros_like(features.init_depth).repeat({1, 2, 1, 1});

  for (int64_t k = 0; k < options_.gru_iters; ++k) {
    const bool last = k + 1 == options_.gru_iters;
    DepthUpdateBlockImpl::Output step;
    {
      ScopedStage stage(observer, Stage::kGru);
      if (full_graph) {
        // Gradients cross iterations only through the hidden states, as in the reference.
        depth = depth.detach();
        depth_grad = depth_grad.detach();
      }
      const auto whitened = whiten(depth);
      if (full_graph) {
        // The gradient GRU never reaches the output (NETWORK.md §0.1): only the training graph runs it.
        auto grad_step = update_block_->forward(hidden_grad, state.context, whitened, depth_grad, /*with_mask=*/false);
        hidden_grad = grad_step.hidden;
        depth_grad = torch::clamp(depth_grad + grad_step.delta_depth_grad, -options_.grad_clamp, options_.grad_clamp);
        pass.train.depth_grad.push_back(depth_grad);
      }
      // Only the last mask reaches the output, and with diffusion not even the last depth update.
      const bool keep_delta = full_graph || !last || !options_.use_diffusion || forward.keep_last_gru_depth;
      step = update_depth_->forward(hidden_depth, state.context, whitened, /*with_mask=*/full_graph || last, keep_delta);
      hidden_depth = step.hidden;
      if (keep_delta) depth = depth + step.delta_depth;
      if (last && (!options_.use_diffusion || forward.keep_last_gru_depth || full_graph)) pass.gru_depth = depth;
    }
    if (last && options_.use_diffusion) {
      ScopedStage stage(observer, Stage::kDiffusion);
      if (full_graph) {
        const auto noise =
            lrdm_->predict_noise(features.init_depth, hidden_depth, diffusion::derive_seed(seed, kNoisePassStream));
        pass.train.noise_predicted = noise.predicted;
        pass.train.noise_target = noise.target;
        pass.train.noise_timesteps = noise.timesteps;
      }
      depth = lrdm_->sample(features.init_depth, hidden_depth, forward.x_T, seed);
      pass.train.diffusion_depth = depth;
    }
    if (!full_graph && !last) continue;
    torch::Tensor up;
    {
      ScopedStage stage(observer, Stage::kUpsample);
      up = to_output_depth(convex_upsample(depth, step.up_mask, kGruDownsampleRate));
    }
    torch::Tensor refined;
    {
      ScopedStage stage(observer, Stage::kSpn);
      refined = prop_layer_->forward(up, features.spn_guide, sparse_depth_mm, features.spn_conf);
    }
    if (full_graph) {
      pass.train.depth_before_spn_mm.push_back(up);
      pass.train.depth_mm.push_back(refined);
    }
    pass.depth_before_spn_mm = up;
    pass.depth_mm = refined;
  }
}

InferenceOutput EndoDdcImpl::infer(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                                   const ForwardOptions& forward) {
  TORCH_CHECK(!is_training(), "EndoDdc::infer: the model is in training mode; call eval() first "
                              "(BatchNorm and dropout behave differently in training)");
  check_network_inputs(rgb, sparse_depth_mm, prop_layer_->parameters(/*recurse=*/false).front(), "EndoDdc");
  c10::InferenceMode inference_mode;
  Pass pass;
  run(rgb, sparse_depth_mm, forward, /*full_graph=*/false, pass);
  InferenceOutput out;
  out.depth_mm = pass.depth_mm;
  out.depth_before_spn_mm = pass.depth_before_spn_mm;
  out.init_depth = pass.train.init_depth;
  out.gru_depth = pass.gru_depth;
  out.diffusion_depth = pass.train.diffusion_depth;
  return out;
}

TrainingOutput EndoDdcImpl::forward_train(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                                          const ForwardOptions& forward) {
  check_network_inputs(rgb, sparse_depth_mm, prop_layer_->parameters(/*recurse=*/false).front(), "EndoDdc");
  Pass pass;
  run(rgb, sparse_depth_mm, forward, /*full_graph=*/true, pass);
  return std::move(pass.train);
}

}  // namespace endoddc::model

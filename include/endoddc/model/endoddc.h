// The assembled EndoDDC network (NETWORK.md §2): backbone, depth and gradient ConvGRUs, conditional
// DDIM refinement at the last iteration, convex upsampling and DySPN.
#pragma once

#include <optional>
#include <vector>

#include <torch/torch.h>

#include "endoddc/diffusion/lrdm.h"
#include "endoddc/model/backbone.h"
#include "endoddc/model/dyspn.h"
#include "endoddc/model/input_rules.h"
#include "endoddc/model/model_options.h"
#include "endoddc/model/stage_observer.h"
#include "endoddc/model/update_blocks.h"

namespace endoddc::model {

/// Rate between the input and the GRU grid (= kInputMultiple).
constexpr int64_t kGruDownsampleRate = kInputMultiple;

struct ForwardOptions {
  /// Replaces the seeded standard-normal draw of the diffusion (tests, reference parity): x_T itself
  /// with `diffusion.init = noise`, the noise that forward-diffuses the coarse depth with
  /// `coarse_depth`. [B,1,gh,gw] on the UNet grid (the official grid, or the padded native grid; a
  /// native [B,1,H/4,W/4] map is padded).
  c10::optional<torch::Tensor> x_T;
  /// Seed of the diffusion noise. Inference (and forward_train in eval mode): the sampler's seed,
  /// the ModelOptions seed when unset. Training: the step's seed (a trainer passes one per step, e.g.
  /// derived from its run seed and step, so a resumed run draws the same noise); unset = the
  /// module's training stream, which advances at every call (training_calls()).
  std::optional<uint64_t> seed;
  /// Also run the depth head at the last iteration (inference skips it: the diffusion replaces it).
  bool keep_last_gru_depth = false;
  /// Receives stage boundaries (optional).
  StageObserver* observer = nullptr;
};

struct InferenceOutput {
  torch::Tensor depth_mm;             // [B,1,H,W] after DySPN (float32)
  torch::Tensor depth_before_spn_mm;  // [B,1,H,W] after convex upsampling (and exp)
  torch::Tensor init_depth;           // [B,1,H/4,W/4] backbone coarse depth (network units)
  torch::Tensor gru_depth;            // [B,1,H/4,W/4] depth GRU at the last iteration (if kept)
  torch::Tensor diffusion_depth;      // [B,1,H/4,W/4] de-normalised diffusion sample (if enabled)
};

/// Everything the training losses need (NETWORK.md §11.1).
struct TrainingOutput {
  std::vector<torch::Tensor> depth_mm;             // per iteration [B,1,H,W], after DySPN
  std::vector<torch::Tensor> depth_before_spn_mm;  // per iteration [B,1,H,W]
  std::vector<torch::Tensor> depth_grad;           // per iteration [B,2,H/4,W/4], clamped to ±grad_clamp
  torch::Tensor noise_predicted;                   // diffusion ε̂ (undefined without diffusion)
  torch::Tensor noise_target;                      // diffusion ε
  torch::Tensor noise_timesteps;                   // [B] int64 CPU: the t of the noise pass
  torch::Tensor diffusion_depth;                   // [B,1,H/4,W/4] the de-normalised DDIM sample
  torch::Tensor init_depth;                        // [B,1,H/4,W/4]
  uint64_t diffusion_seed = 0;                     // the seed this call's noise was drawn from
};

/// Inputs everywhere: rgb [B,3,H,W] ImageNet-normalised float, sparse depth [B,1,H,W] float mm
/// (0 = missing), the model's device and dtype; H and W as input_rules.h (multiples of 4, at least
/// 32). Throws c10::Error (TORCH_CHECK) on contract violations (check_network_inputs).
///
/// One network loop serves both entry points: infer runs its pruned subset, forward_train the whole
/// graph; in eval mode both give the same final depth for the same inputs and seed.
class EndoDdcImpl : public torch::nn::Module {
 public:
  explicit EndoDdcImpl(const ModelOptions& options);

  /// The pruned inference path: no gradient GRU, no training noise pass, upsampling and SPN once,
  /// all under torch::InferenceMode. Deterministic for a given input and seed. The module must be in
  /// eval mode (BatchNorm and dropout differ in training): c10::Error otherwise.
  InferenceOutput infer(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                        const ForwardOptions& forward = {});

  /// The full training graph (both GRUs, SPN at every iteration, the noise-prediction pass). In
  /// training mode every call draws fresh diffusion noise (see ForwardOptions::seed); in eval mode it
  /// draws what infer draws (validation losses of the inference result).
  TrainingOutput forward_train(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                               const ForwardOptions& forward = {});

  const ModelOptions& options() const { return options_; }
  /// The diffusion noise infer draws for inputs of batch x height x width (H, W of the input, not
  /// the GRU grid) with the model's seed; ForwardOptions::x_T = this reproduces infer exactly. With
  /// DDIM eta > 0 the sampler draws more noise per step, so this is not all of it.
  torch::Tensor diffusion_noise(int64_t batch, int64_t height, int64_t width, const torch::TensorOptions& options) const;
  /// Switches the diffusion's inference schedule (diffusion.sampling_steps, timestep_spacing,
  /// start_step); the weights stay. Throws std::invalid_argument (schedule unchanged) for a bad one.
  void set_diffusion_sampling(int64_t sampling_steps, diffusion::TimestepSpacing spacing, int64_t start_step);
  /// Calls of forward_train in training mode without an explicit seed so far: the position of the
  /// training noise stream (a checkpoint stores it; set_training_calls restores it).
  uint64_t training_calls() const { return training_calls_; }
  void set_training_calls(uint64_t calls) { training_calls_ = calls; }

 private:
  struct Pass;
  /// The network loop. full_graph: everything forward_train returns; otherwise only what reaches
  /// the output of the last iteration.
  void run(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm, const ForwardOptions& forward,
           bool full_graph, Pass& pass);
  torch::Tensor to_output_depth(const torch::Tensor& network_depth) const;  // exp in `exp` format

  ModelOptions options_;
  Backbone backbone_{nullptr};
  Dyspn prop_layer_{nullptr};
  GradientUpdateBlock update_block_{nullptr};
  DepthUpdateBlock update_depth_{nullptr};
  diffusion::Lrdm lrdm_{nullptr};
  uint64_t training_calls_ = 0;
};
TORCH_MODULE(EndoDdc);

}  // namespace endoddc::model

// The one network loop behind infer and forward_train: the same depth in eval mode, fresh diffusion
// noise at every training step, and no inference on a module in training mode.
#include <gtest/gtest.h>

#include "endoddc/model/endoddc.h"

namespace endoddc::model {
namespace {

struct Inputs {
  torch::Tensor rgb, sparse_mm;
};

Inputs make_inputs(int64_t height = 64, int64_t width = 96) {
  torch::manual_seed(21);
  Inputs in;
  in.rgb = torch::randn({2, 3, height, width});
  const auto gt = 20.0 + 60.0 * torch::rand({2, 1, height, width});
  in.sparse_mm = gt * (torch::rand({2, 1, height, width}) < 0.02).to(torch::kFloat);
  return in;
}

EndoDdc make_model(ModelOptions options = preset("tiny")) {
  torch::manual_seed(4);
  EndoDdc model(options);
  torch::NoGradGuard no_grad;
  // A spread-out coarse depth (an untrained ReLU head is near zero) and a non-trivial DySPN, so the
  // comparison covers every stage.
  model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  for (auto& p : model->named_parameters()) {
    if (p.key().rfind("prop_layer.conv_offset_aff", 0) == 0) p.value().normal_(0.0, 0.01);
  }
  return model;
}

TEST(NetworkLoop, ForwardTrainInEvalModeEqualsInfer) {
  for (const bool diffusion : {true, false}) {
    auto options = preset("tiny");
    options.use_diffusion = diffusion;
    // The pre-fill is one more stage of the same loop; the plain network is the other case.
    if (!diffusion) options.prefill = PrefillSource::kNearest;
    auto model = make_model(options);
    model->eval();
    const auto in = make_inputs();
    ForwardOptions forward;
    forward.seed = 77;
    const auto inferred = model->infer(in.rgb, in.sparse_mm, forward);
    torch::NoGradGuard no_grad;
    const auto trained = model->forward_train(in.rgb, in.sparse_mm, forward);
    ASSERT_EQ(trained.depth_mm.size(), static_cast<size_t>(options.gru_iters));
    // Same loop, same seed, same kernels: bit-identical, not merely close.
    EXPECT_TRUE(torch::equal(trained.depth_mm.back(), inferred.depth_mm)) << "diffusion " << diffusion;
    EXPECT_TRUE(torch::equal(trained.depth_before_spn_mm.back(), inferred.depth_before_spn_mm));
    EXPECT_TRUE(torch::equal(trained.init_depth, inferred.init_depth));
    if (diffusion) {
      EXPECT_TRUE(torch::equal(trained.diffusion_depth, inferred.diffusion_depth));
      EXPECT_TRUE(trained.noise_predicted.defined());
    } else {
      EXPECT_FALSE(trained.noise_predicted.defined());
    }
  }
}

TEST(NetworkLoop, EvalModeForwardTrainIsRepeatable) {
  auto model = make_model();
  model->eval();
  const auto in = make_inputs();
  torch::NoGradGuard no_grad;
  const auto a = model->forward_train(in.rgb, in.sparse_mm);
  const auto b = model->forward_train(in.rgb, in.sparse_mm);
  // Validation draws the inference noise: the same every time.
  EXPECT_EQ(a.diffusion_seed, b.diffusion_seed);
  EXPECT_TRUE(torch::equal(a.depth_mm.back(), b.depth_mm.back()));
  EXPECT_EQ(model->training_calls(), 0u);
}

TEST(NetworkLoop, TrainingStepsDrawFreshNoise) {
  auto model = make_model();
  model->train();
  const auto in = make_inputs();
  torch::NoGradGuard no_grad;  // the draws, not the gradients, are under test
  const auto first = model->forward_train(in.rgb, in.sparse_mm);
  const auto second = model->forward_train(in.rgb, in.sparse_mm);
  EXPECT_EQ(model->training_calls(), 2u);
  EXPECT_NE(first.diffusion_seed, second.diffusion_seed);
  // Different t, different noise target, different x_T (hence a different DDIM sample).
  EXPECT_FALSE(torch::equal(first.noise_timesteps, second.noise_timesteps));
  EXPECT_FALSE(torch::equal(first.noise_target, second.noise_target));
  EXPECT_FALSE(torch::equal(first.diffusion_depth, second.diffusion_depth));
  // The training draws never reuse the inference seed's noise.
  model->eval();
  const auto evaluation = model->forward_train(in.rgb, in.sparse_mm);
  EXPECT_NE(evaluation.diffusion_seed, first.diffusion_seed);
  EXPECT_NE(evaluation.diffusion_seed, second.diffusion_seed);
}

TEST(NetworkLoop, TrainingStreamIsReproducibleAndRestorable) {
  const auto in = make_inputs();
  torch::NoGradGuard no_grad;
  auto a = make_model();
  a->train();
  (void)a->forward_train(in.rgb, in.sparse_mm);
  const auto a_second = a->forward_train(in.rgb, in.sparse_mm);
  // A fresh model whose stream is set to the same position draws the same noise (resume).
  auto b = make_model();
  b->train();
  b->set_training_calls(1);
  const auto b_second = b->forward_train(in.rgb, in.sparse_mm);
  EXPECT_EQ(a_second.diffusion_seed, b_second.diffusion_seed);
  EXPECT_TRUE(torch::equal(a_second.noise_target, b_second.noise_target));
  EXPECT_TRUE(torch::equal(a_second.noise_timesteps, b_second.noise_timesteps));
  // A caller-given step seed replaces the stream and does not advance it.
  ForwardOptions step;
  step.seed = 1234;
  const auto x = b->forward_train(in.rgb, in.sparse_mm, step);
  const auto y = b->forward_train(in.rgb, in.sparse_mm, step);
  EXPECT_EQ(b->training_calls(), 2u);
  EXPECT_EQ(x.diffusion_seed, 1234u);
  EXPECT_TRUE(torch::equal(x.noise_target, y.noise_target));
}

TEST(NetworkLoop, InferOnATrainingModuleIsAnError) {
  auto model = make_model();
  model->train();
  const auto in = make_inputs();
  try {
    (void)model->infer(in.rgb, in.sparse_mm);
    FAIL() << "infer accepted a module in training mode";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what_without_backtrace()).find("training mode"), std::string::npos);
  }
}

TEST(NetworkLoop, InputsMustMatchTheModelsDtype) {
  auto model = make_model();
  model->eval();
  const auto in = make_inputs();
  EXPECT_THROW((void)model->infer(in.rgb.to(torch::kDouble), in.sparse_mm.to(torch::kDouble)), c10::Error);
  EXPECT_THROW((void)model->infer(in.rgb.to(torch::kInt), in.sparse_mm), c10::Error);
  // The backbone applies the same check on its own.
  Backbone backbone(preset("tiny"));
  EXPECT_THROW((void)backbone->forward(in.rgb.to(torch::kDouble), in.sparse_mm.to(torch::kDouble)), c10::Error);
  EXPECT_THROW((void)backbone->forward(in.rgb.narrow(2, 0, 62), in.sparse_mm.narrow(2, 0, 62)), c10::Error);
}

}  // namespace
}  // namespace endoddc::model

// Training mode returns everything the losses need and gradients reach every trainable parameter.
#include <gtest/gtest.h>

#include "endoddc/model/endoddc.h"

namespace endoddc::model {
namespace {

// The reference's gradient block computes a convex mask that nothing consumes; it never receives a
// gradient (the reference trains with find_unused_parameters for this reason).
bool is_dead_by_design(const std::string& name) { return name.rfind("update_block.mask.", 0) == 0; }

TEST(TrainingGradients, EveryTrainableParameterGetsAFiniteGradient) {
  torch::manual_seed(3);
  auto options = preset("tiny");
  EndoDdc model(options);
  model->train();
  {
    // DySPN's offset/affinity convolution starts at zero, which blocks the gradient to the guidance
    // head at step 0; give it the small non-zero weights it has after any training step.
    torch::NoGradGuard no_grad;
    model->named_parameters()["prop_layer.conv_offset_aff.weight"].normal_(0.0, 1e-2);
  }
  const auto rgb = torch::randn({2, 3, 64, 64});
  const auto gt = 20.0 + 60.0 * torch::rand({2, 1, 64, 64});
  const auto sparse = gt * (torch::rand({2, 1, 64, 64}) < 0.05).to(torch::kFloat);
  const auto out = model->forward_train(rgb, sparse);

  ASSERT_EQ(out.depth_mm.size(), static_cast<std::size_t>(options.gru_iters));
  ASSERT_EQ(out.depth_before_spn_mm.size(), static_cast<std::size_t>(options.gru_iters));
  ASSERT_EQ(out.depth_grad.size(), static_cast<std::size_t>(options.gru_iters));
  ASSERT_TRUE(out.noise_predicted.defined() && out.noise_target.defined());
  EXPECT_EQ(out.noise_predicted.sizes(), out.noise_target.sizes());
  EXPECT_LE(out.depth_grad.back().abs().max().item<double>(), options.grad_clamp);

  // A loss touching every output, like the trainer's (depth, gradient and noise terms).
  auto loss = (out.noise_predicted - out.noise_target).pow(2).mean();
  for (std::size_t k = 0; k < out.depth_mm.size(); ++k) {
    loss = loss + (out.depth_mm[k] - gt).abs().mean() + out.depth_grad[k].abs().mean();
  }
  loss.backward();

  std::size_t checked = 0;
  for (const auto& item : model->named_parameters()) {
    const auto& p = item.value();
    if (!p.requires_grad()) continue;
    if (is_dead_by_design(item.key())) {
      EXPECT_FALSE(p.grad().defined() && p.grad().abs().sum().item<double>() > 0) << item.key();
      continue;
    }
    ASSERT_TRUE(p.grad().defined()) << "no gradient reaches " << item.key();
    EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>()) << item.key();
    EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0) << "zero gradient at " << item.key();
    ++checked;
  }
  EXPECT_GT(checked, 100u);
}

}  // namespace
}  // namespace endoddc::model

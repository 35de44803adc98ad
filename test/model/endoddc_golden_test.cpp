// Whole-model parity with the reference forward at 228x304 (official 64x64 diffusion grid, x_T given,
// batch quantiles, linear depth), see ../shared/golden/README.md.
#include <gtest/gtest.h>

#include "endoddc/model/endoddc.h"
#include "endoddc/model/model_options_io.h"
#include "support/golden.h"
#include "support/shared_paths.h"

namespace endoddc::model {
namespace {

TEST(EndoDdcGolden, ReferenceForwardAt228x304) {
  const auto g = test::load_golden("endoddc_full.safetensors");
  // The shipped configuration for reference parity.
  const auto options = load_model_options(test::source_dir() + "/config/model/paper_official.yaml");
  ASSERT_EQ(options.diffusion.grid, diffusion::DiffusionGrid::kOfficial);
  ASSERT_EQ(options.diffusion.init, diffusion::DiffusionInit::kNoise);
  EndoDdc model(options);
  test::golden_fill(*model, "");
  {
    torch::NoGradGuard no_grad;
    // The golden run sets this bias so that the coarse depth is not all zero.
    model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  }
  model->eval();
  ForwardOptions forward;
  forward.x_T = g.at("in.x_T");
  forward.keep_last_gru_depth = true;
  const auto out = model->infer(g.at("in.rgb"), g.at("in.sparse_depth"), forward);
  test::expect_golden_close(out.gru_depth, g.at("out.gru_depth"), test::kGoldenTolerance, "gru_depth");
  test::expect_golden_close(out.diffusion_depth, g.at("out.diffusion_depth"), test::kDiffusionChainTolerance,
                            "diffusion_depth");
  test::expect_golden_close(out.depth_before_spn_mm, g.at("out.pred_before_spn"), test::kDiffusionChainTolerance,
                            "pred_before_spn");
  test::expect_golden_close(out.depth_mm, g.at("out.pred"), test::kDiffusionChainTolerance, "pred");
}

}  // namespace
}  // namespace endoddc::model

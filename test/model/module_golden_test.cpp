// Module-level parity with the reference PyTorch modules (golden tensors, parameters filled by the
// README's rule from their full reference names).
#include <gtest/gtest.h>

#include "endoddc/model/backbone.h"
#include "endoddc/model/convex_upsample.h"
#include "endoddc/model/dyspn.h"
#include "endoddc/model/pvt_encoder.h"
#include "endoddc/model/sep_conv_gru.h"
#include "endoddc/model/update_blocks.h"
#include "support/golden.h"

namespace endoddc::model {
namespace {

using test::expect_golden_close;
using test::kGoldenTolerance;
using test::load_golden;

const ModelOptions kPaper = preset("paper");

TEST(ModuleGolden, SepConvGru) {
  const auto g = load_golden("sepconvgru.safetensors");
  SepConvGru gru(64, 128);
  test::golden_fill(*gru, "update_block.gru");
  gru->eval();
  torch::NoGradGuard no_grad;
  expect_golden_close(gru->forward(g.at("in.h"), g.at("in.x")), g.at("out.h"), kGoldenTolerance, "h");
}

TEST(ModuleGolden, GradientUpdateBlock) {
  const auto g = load_golden("update_block.safetensors");
  GradientUpdateBlock block(kPaper, 4);
  test::golden_fill(*block, "update_block");
  block->eval();
  torch::NoGradGuard no_grad;
  const auto out = block->forward(g.at("in.net"), g.at("in.inp"), g.at("in.depth"), g.at("in.depth_grad"));
  expect_golden_close(out.hidden, g.at("out.net"), kGoldenTolerance, "net");
  expect_golden_close(out.up_mask, g.at("out.up_mask"), kGoldenTolerance, "up_mask");
  expect_golden_close(out.delta_depth_grad, g.at("out.delta_depth_grad"), kGoldenTolerance, "delta_depth_grad");
}

TEST(ModuleGolden, DepthUpdateBlock) {
  const auto g = load_golden("update_depth.safetensors");
  DepthUpdateBlock block(kPaper, 4);
  test::golden_fill(*block, "update_depth");
  block->eval();
  torch::NoGradGuard no_grad;
  const auto out = block->forward(g.at("in.net"), g.at("in.inp"), g.at("in.depth"));
  expect_golden_close(out.hidden, g.at("out.net"), kGoldenTolerance, "net");
  expect_golden_close(out.up_mask, g.at("out.up_mask"), kGoldenTolerance, "up_mask");
  expect_golden_close(out.delta_depth, g.at("out.delta_depth"), kGoldenTolerance, "delta_depth");
}

TEST(ModuleGolden, ConvexUpsample) {
  const auto g = load_golden("convex_upsample.safetensors");
  const auto up = convex_upsample(g.at("in.depth"), g.at("in.mask"), 4);
  EXPECT_EQ(up.size(2), 4 * g.at("in.depth").size(2));
  EXPECT_EQ(up.size(3), 4 * g.at("in.depth").size(3));
  expect_golden_close(up, g.at("out.depth_up"), kGoldenTolerance, "depth_up");
}

TEST(ModuleGolden, Dyspn) {
  const auto g = load_golden("dyspn.safetensors");
  Dyspn spn(kPaper.spn);
  test::golden_fill(*spn, "prop_layer");
  // The fixed cross of base offsets is not filled: (0,-1), (-1,0), (0,0), (1,0), (0,1) in (x, y).
  const auto base = spn->named_parameters()["offset_3x3"];
  EXPECT_TRUE(torch::equal(base.view({5, 2}), torch::tensor({{0.f, -1.f}, {-1.f, 0.f}, {0.f, 0.f}, {1.f, 0.f}, {0.f, 1.f}})));
  EXPECT_FALSE(base.requires_grad());
  torch::NoGradGuard no_grad;
  const auto out = spn->forward(g.at("in.depth"), g.at("in.guide"), g.at("in.sparse_depth"), g.at("in.confidence"));
  expect_golden_close(out, g.at("out.depth"), kGoldenTolerance, "depth");
}

TEST(ModuleGolden, PvtEncoder) {
  const auto g = load_golden("pvt_encoder.safetensors");
  PvtEncoder former(kPaper.backbone);
  test::golden_fill(*former, "backbone.former");
  former->eval();
  torch::NoGradGuard no_grad;
  const auto f = former->forward(g.at("in.x"));
  expect_golden_close(f.fe2, g.at("out.fe2"), kGoldenTolerance, "fe2");
  expect_golden_close(f.fe3, g.at("out.fe3"), kGoldenTolerance, "fe3");
  expect_golden_close(f.fe4, g.at("out.fe4"), kGoldenTolerance, "fe4");
  expect_golden_close(f.fe5, g.at("out.fe5"), kGoldenTolerance, "fe5");
  expect_golden_close(f.fe6, g.at("out.fe6"), kGoldenTolerance, "fe6");
  expect_golden_close(f.fe7, g.at("out.fe7"), kGoldenTolerance, "fe7");
}

TEST(ModuleGolden, Backbone) {
  const auto g = load_golden("backbone.safetensors");
  Backbone backbone(kPaper);
  test::golden_fill(*backbone, "backbone");
  backbone->eval();
  torch::NoGradGuard no_grad;
  const auto out = backbone->forward(g.at("in.rgb"), g.at("in.sparse_depth"));
  expect_golden_close(out.init_depth, g.at("out.init_depth"), kGoldenTolerance, "init_depth");
  expect_golden_close(out.spn_guide, g.at("out.spn_guide"), kGoldenTolerance, "spn_guide");
  expect_golden_close(out.spn_conf, g.at("out.spn_confidence"), kGoldenTolerance, "spn_confidence");
  expect_golden_close(out.context, g.at("out.context"), kGoldenTolerance, "context");
}

}  // namespace
}  // namespace endoddc::model

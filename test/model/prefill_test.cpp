// The network's classical pre-fill: what the depth stem sees, and that it changes only that.
#include <gtest/gtest.h>

#include "endoddc/data/baselines.h"
#include "endoddc/data/triangulated_fill.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/model/prefill.h"

namespace endoddc::model {
namespace {

torch::Tensor sparse_batch() {
  torch::manual_seed(3);
  const auto gt = 20.0 + 60.0 * torch::rand({2, 1, 32, 48});
  auto sparse = gt * (torch::rand({2, 1, 32, 48}) < 0.05).to(torch::kFloat);
  sparse[1].zero_();  // an image without samples
  sparse[1][0][5][7] = 42.0;
  return sparse;
}

TEST(Prefill, NoneIsTheSparseMapItself) {
  const auto sparse = sparse_batch();
  EXPECT_TRUE(prefill_depth(sparse, PrefillSource::kNone).is_same(sparse));
}

TEST(Prefill, EachImageGetsItsOwnClassicalFill) {
  const auto sparse = sparse_batch();
  const auto nearest = prefill_depth(sparse, PrefillSource::kNearest);
  const auto ip_basic = prefill_depth(sparse, PrefillSource::kIpBasic);
  const auto linear = prefill_depth(sparse, PrefillSource::kLinear);
  ASSERT_EQ(nearest.sizes(), sparse.sizes());
  ASSERT_EQ(linear.sizes(), sparse.sizes());
  for (int64_t b = 0; b < 2; ++b) {
    EXPECT_TRUE(torch::equal(linear[b], data::linear_fill(sparse[b])));
    EXPECT_TRUE(torch::equal(nearest[b], data::nearest_fill(sparse[b])));
    EXPECT_TRUE(torch::equal(ip_basic[b], data::ip_basic_fill(sparse[b], data::ip_basic_options_for(sparse[b]))));
  }
  // One sample fills its whole image; the fill is dense and keeps the samples.
  EXPECT_TRUE(torch::all(nearest[1] == 42.0).item<bool>());
  EXPECT_TRUE(torch::all(nearest > 0).item<bool>());
  const auto measured = sparse > 0;
  EXPECT_TRUE(torch::equal(nearest.masked_select(measured), sparse.masked_select(measured)));
}

TEST(Prefill, SamplesDeeperThanIpBasicsDefaultRangeAreFilled) {
  // An outlier at twice a 90 mm depth is beyond IP-Basic's default inversion depth (110 mm).
  auto sparse = torch::zeros({1, 1, 16, 16});
  sparse[0][0][3][3] = 90.0;
  sparse[0][0][12][12] = 180.0;
  const auto filled = prefill_depth(sparse, PrefillSource::kIpBasic);
  EXPECT_TRUE(torch::all(filled > 0).item<bool>());
  EXPECT_LE(filled.max().item<double>(), 180.0 + 1e-3);
}

TEST(Prefill, AnImageWithoutSamplesStaysEmpty) {
  const auto empty = torch::zeros({1, 1, 16, 16});
  EXPECT_EQ(prefill_depth(empty, PrefillSource::kNearest).abs().sum().item<double>(), 0.0);
}

TEST(Prefill, OnlyTheDepthStemsInputChanges) {
  // Same weights, same inputs: the pre-fill changes the coarse depth (the stem sees a dense map)
  // and nothing of the network's shape; a dense sparse map is its own nearest fill, so there the
  // two models agree exactly.
  auto plain_options = preset("tiny");
  plain_options.use_diffusion = false;
  auto filled_options = plain_options;
  filled_options.prefill = PrefillSource::kNearest;
  torch::manual_seed(4);
  EndoDdc plain(plain_options);
  EndoDdc filled(filled_options);
  {
    torch::NoGradGuard no_grad;
    const auto from = plain->named_parameters();
    for (auto& p : filled->named_parameters()) p.value().copy_(from[p.key()]);
  }
  plain->eval();
  filled->eval();
  torch::manual_seed(5);
  const auto rgb = torch::randn({1, 3, 32, 48});
  const auto dense = 20.0 + 60.0 * torch::rand({1, 1, 32, 48});
  const auto sparse = dense * (torch::rand({1, 1, 32, 48}) < 0.05).to(torch::kFloat);
  EXPECT_TRUE(torch::equal(plain->infer(rgb, dense).init_depth, filled->infer(rgb, dense).init_depth));
  EXPECT_FALSE(torch::equal(plain->infer(rgb, sparse).init_depth, filled->infer(rgb, sparse).init_depth));
}

}  // namespace
}  // namespace endoddc::model

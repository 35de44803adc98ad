#include "endoddc/data/synthetic_colon_dataset.h"

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"
#include "endoddc/data/transforms.h"

namespace endoddc::data {
namespace {

SyntheticColonDatasetOptions small_options() {
  SyntheticColonDatasetOptions o;
  o.render.height = 32;
  o.render.width = 40;
  o.frames = 6;
  o.frames_per_sequence = 4;
  o.seed = 17;
  return o;
}

TEST(SyntheticColonDataset, SamplesFollowTheContract) {
  SyntheticColonDataset ds(small_options());
  ASSERT_EQ(ds.size().value(), 6u);
  const auto s = ds.get(5);
  check_sample(s);
  EXPECT_EQ(s.rgb.sizes(), (std::vector<int64_t>{3, 32, 40}));
  EXPECT_GE(s.rgb.min().item<float>(), 0.0f);
  EXPECT_LE(s.rgb.max().item<float>(), 1.0f);
  EXPECT_EQ(s.K, c3vd_camera().at_size(40, 32));
  EXPECT_EQ(s.id, "synthetic/seed17/seq1/1");
  // The default processing: the reference's 500 uniform points, exact GT values.
  const auto m = s.sparse_depth_mm > 0;
  EXPECT_EQ(m.sum().item<int64_t>(), 500);
  EXPECT_TRUE(torch::equal(s.sparse_depth_mm.masked_select(m), s.gt_depth_mm.masked_select(m)));
  EXPECT_LE(s.gt_depth_mm.max().item<float>(), 100.0f);
}

TEST(SyntheticColonDataset, DeterministicPerIndexAndEpoch) {
  SyntheticColonDataset a(small_options()), b(small_options());
  const auto x = a.get(2), y = b.get(2);
  EXPECT_TRUE(torch::equal(x.rgb, y.rgb));
  EXPECT_TRUE(torch::equal(x.gt_depth_mm, y.gt_depth_mm));
  EXPECT_TRUE(torch::equal(x.sparse_depth_mm, y.sparse_depth_mm));
  // Reading other indices first changes nothing.
  b.get(5);
  b.get(0);
  EXPECT_TRUE(torch::equal(b.get(2).sparse_depth_mm, x.sparse_depth_mm));
  // Another epoch draws other sparse points from the same frame.
  b.set_epoch(1);
  const auto z = b.get(2);
  EXPECT_TRUE(torch::equal(z.gt_depth_mm, x.gt_depth_mm));
  EXPECT_FALSE(torch::equal(z.sparse_depth_mm, x.sparse_depth_mm));
  // Sequences are different scenes; frames of one sequence move along one path.
  EXPECT_NE(a.scene(0)->seed(), a.scene(1)->seed());
  EXPECT_FALSE(torch::equal(a.get(0).gt_depth_mm, a.get(4).gt_depth_mm));
}

TEST(SyntheticColonDataset, WorksWithADataLoaderAndTransforms) {
  SampleProcessing p;
  p.transform = std::make_shared<EvalPreprocess>(EvalPreprocessOptions{32, 24, 32, DepthInterpolation::kNearest});
  p.sparse->uniform_count = 50;
  auto loader = torch::data::make_data_loader(SyntheticColonDataset(small_options(), p),
                                              torch::data::DataLoaderOptions().batch_size(3).workers(2));
  int batches = 0;
  for (const auto& batch : *loader) {
    const auto b = collate(batch);
    EXPECT_EQ(b.rgb.sizes(), (std::vector<int64_t>{3, 3, 24, 32}));
    EXPECT_EQ(b.intrinsics.sizes(), (std::vector<int64_t>{3, 4}));
    EXPECT_TRUE(torch::all((b.sparse_depth_mm > 0).sum({1, 2, 3}) == 50).item<bool>());
    ++batches;
  }
  EXPECT_EQ(batches, 2);
}

TEST(SyntheticColonDataset, RejectsBadOptions) {
  auto o = small_options();
  o.frames_per_sequence = 0;
  EXPECT_THROW(SyntheticColonDataset{o}, DataError);
  o = small_options();
  o.render.max_depth_mm = -1.0;
  EXPECT_THROW(SyntheticColonDataset{o}, DataError);
}

}  // namespace
}  // namespace endoddc::data

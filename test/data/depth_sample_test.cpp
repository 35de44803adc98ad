#include "endoddc/data/depth_sample.h"

#include <gtest/gtest.h>

#include "endoddc/data/random.h"

namespace endoddc::data {
namespace {

DepthSample sample(int64_t h, int64_t w, float v) {
  return {torch::full({3, h, w}, v), torch::zeros({1, h, w}), torch::full({1, h, w}, 10.0f), {1, 2, 3, 4}, "s"};
}

TEST(DepthSample, CollateStacks) {
  const auto b = collate({sample(4, 5, 0.1f), sample(4, 5, 0.2f)});
  EXPECT_EQ(b.rgb.sizes(), (std::vector<int64_t>{2, 3, 4, 5}));
  EXPECT_EQ(b.gt_depth_mm.sizes(), (std::vector<int64_t>{2, 1, 4, 5}));
  EXPECT_EQ(b.intrinsics[1][3].item<float>(), 4.0f);
  EXPECT_EQ(b.ids.size(), 2u);
  EXPECT_ANY_THROW(collate({sample(4, 5, 0.1f), sample(4, 6, 0.1f)}));
  EXPECT_ANY_THROW(collate({}));
  auto bad = sample(4, 5, 0.1f);
  bad.gt_depth_mm = torch::zeros({4, 5});
  EXPECT_ANY_THROW(check_sample(bad));
}

TEST(DepthSample, ImagenetNormalize) {
  auto rgb = torch::stack({torch::full({2, 2}, 0.485f), torch::full({2, 2}, 0.456f), torch::full({2, 2}, 0.406f + 0.225f)});
  const auto n = imagenet_normalize(rgb);
  EXPECT_NEAR(n[0][0][0].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(n[2][1][1].item<float>(), 1.0f, 1e-5);
  EXPECT_EQ(imagenet_normalize(rgb.unsqueeze(0)).sizes(), (std::vector<int64_t>{1, 3, 2, 2}));
  EXPECT_ANY_THROW(imagenet_normalize(torch::zeros({2, 4, 4})));
}

TEST(Rng, SeededAndInRange) {
  Rng a(1), b(1), c(2);
  EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(a.next_u64(), c.next_u64());
  double sum = 0.0;
  int hist[7] = {0};
  for (int i = 0; i < 70000; ++i) {
    const double u = a.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    ++hist[a.below(7)];
  }
  EXPECT_NEAR(sum / 70000, 0.5, 0.01);
  for (int h : hist) EXPECT_NEAR(h, 10000, 400);
  EXPECT_NE(mix_seed(1, 2), mix_seed(2, 1));
}

}  // namespace
}  // namespace endoddc::data

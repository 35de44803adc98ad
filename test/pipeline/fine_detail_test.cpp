// The blend toward the samples' linear interpolation: taken where the samples are dense, nothing
// changed where they are sparse or outside the valid pixels; past the samples' hull toward the
// nearest sample near it, the network's depth far from it.
#include "endoddc/pipeline/fine_detail.h"

#include <gtest/gtest.h>

#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/data/triangulated_fill.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

constexpr int64_t kHeight = 64, kWidth = 80;
constexpr double kNetworkPixelPx = 2.0;  // the network runs at half the camera's size

// A curved wall, and a network that is off by a ripple finer than its own pixel could carry.
torch::Tensor wall_mm() {
  const auto y = torch::arange(kHeight, torch::kFloat).view({kHeight, 1}) - kHeight / 2.0;
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, kWidth}) - kWidth / 2.0;
  return (40.0 + 0.01 * (x * x + y * y)).unsqueeze(0).contiguous();
}
torch::Tensor rippled(const torch::Tensor& gt) {
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, 1, kWidth});
  return gt + 0.8 * torch::sin(1.3 * x);
}
double mae(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().mean().item<double>(); }

// The step as the pipeline runs it: on the triangulation of the trusted samples at valid pixels.
torch::Tensor blend(const torch::Tensor& depth, const torch::Tensor& valid, const torch::Tensor& sparse,
                    const torch::Tensor& trusted, const FineDetailOptions& options) {
  return add_fine_detail(depth, valid, sparse, data::SampleTriangulation(trusted & valid), kNetworkPixelPx, options);
}

TEST(FineDetail, DenseSamplesGiveTheirInterpolationSparseOnesLeaveTheNetwork) {
  const auto gt = wall_mm();
  const auto network = rippled(gt);
  const auto valid = torch::ones_like(gt, torch::kBool);
  FineDetailOptions options;
  data::Rng rng(3);

  // A sample every few pixels: triangles far below the crossover; the output is the
  // interpolation, much closer to the wall than the network.
  const auto dense = data::sample_uniform(gt, kHeight * kWidth / 8, rng);
  const auto with_dense = blend(network, valid, dense, dense > 0, options);
  const auto linear = data::triangulated_fill(dense, dense > 0);
  EXPECT_LT(mae(with_dense, gt), 0.3 * mae(network, gt));
  EXPECT_LT((with_dense - linear.value).abs().masked_select(linear.covered).mean().item<double>(), 0.05);

  // Ten samples, tens of pixels apart: in triangles twice the crossover (w < 0.06) the network's
  // depth stays almost as it was.
  const auto sparse = data::sample_uniform(gt, 10, rng);
  const auto with_sparse = blend(network, valid, sparse, sparse > 0, options);
  const auto far = data::triangulated_fill(sparse, sparse > 0).edge_px > 2.0 * options.scale * kNetworkPixelPx;
  ASSERT_GT(far.sum().item<int64_t>(), kHeight * kWidth / 4);
  EXPECT_LT((with_sparse - network).abs().masked_select(far).max().item<double>(), 0.5);
  // A wider crossover takes the interpolation further into sparse regions.
  FineDetailOptions wide = options;
  wide.scale = 100.0;
  const auto hull = data::triangulated_fill(sparse, sparse > 0).covered;
  const auto with_wide = blend(network, valid, sparse, sparse > 0, wide);
  EXPECT_LT((with_wide - data::triangulated_fill(sparse, sparse > 0).value).abs().masked_select(hull).max().item<double>(),
            0.05);
}

// Dense samples on the right half only: their hull ends near x = 40, the left half is past it.
struct HalfCovered {
  torch::Tensor gt, network, valid, samples;
  data::TriangulatedFill fill;
  torch::Tensor outside;  // past the samples' hull
};
HalfCovered half_covered() {
  HalfCovered c;
  c.gt = wall_mm();
  c.network = rippled(c.gt);
  c.valid = torch::ones_like(c.gt, torch::kBool);
  data::Rng rng(9);
  c.samples = data::sample_uniform(c.gt, kHeight * kWidth / 4, rng);
  c.samples.slice(2, 0, kWidth / 2).zero_();
  c.fill = data::triangulated_fill(c.samples, c.samples > 0);
  c.outside = c.fill.covered.logical_not();
  return c;
}

TEST(FineDetail, PastTheHullNearSamplesTakeTheNearestOneAndFarPixelsKeepTheNetwork) {
  const auto c = half_covered();
  const auto& [gt, network, valid, right, fill, outside] = c;
  ASSERT_GT(outside.sum().item<int64_t>(), kHeight * kWidth / 3);
  FineDetailOptions options;
  ASSERT_TRUE(options.beyond_hull);
  options.beyond_hull_scale = options.scale;  // the crossover of the triangles, on this small plate
  const auto out = blend(network, valid, right, right > 0, options);
  // Within two pixels of the nearest sample (resolution_px <= 4, w >= 0.988) the output is the
  // nearest sample's depth; beyond twice the crossover (w < 0.06) it stays the network's.
  const auto near = outside & (fill.resolution_px <= 4.0);
  const auto far = outside & (fill.resolution_px > 2.0 * 2.0 * options.scale * kNetworkPixelPx);
  ASSERT_GT(near.sum().item<int64_t>(), kHeight);
  ASSERT_GT(far.sum().item<int64_t>(), kHeight * 4);
  EXPECT_LT((out - fill.extended).abs().masked_select(near).max().item<double>(), 0.05);
  EXPECT_LT((out - network).abs().masked_select(far).max().item<double>(), 0.1);
  // Inside the hull the same blend as without the extension; with it off nothing outside changes.
  FineDetailOptions hull_only = options;
  hull_only.beyond_hull = false;
  const auto inside_only = blend(network, valid, right, right > 0, hull_only);
  EXPECT_TRUE(torch::equal(inside_only.masked_select(outside), network.masked_select(outside)));
  EXPECT_TRUE(torch::allclose(inside_only.masked_select(fill.covered), out.masked_select(fill.covered)));
}

TEST(FineDetail, ItsOwnCrossoverPastTheHullCarriesTheBorderSamplesFurtherAndLeavesTheHullAlone) {
  const auto c = half_covered();
  const auto& [gt, network, valid, right, fill, outside] = c;
  FineDetailOptions options;
  options.beyond_hull_scale = options.scale;
  FineDetailOptions further = options;
  further.beyond_hull_scale = 25.0 * options.scale;  // a 300 px crossover on this 80 px wide plate
  const auto out = blend(network, valid, right, right > 0, options);
  const auto out_further = blend(network, valid, right, right > 0, further);
  // Inside the hull the blend is the same, bit for bit.
  EXPECT_TRUE(torch::equal(out.masked_select(fill.covered), out_further.masked_select(fill.covered)));
  // Past four times the triangles' crossover (w < 0.004) the network stays; the wide crossover,
  // at most a third of it away there (w > 0.98), takes the nearest sample.
  const auto far = outside & (fill.resolution_px > 4.0 * options.scale * kNetworkPixelPx);
  ASSERT_GT(far.sum().item<int64_t>(), kHeight * 4);
  ASSERT_LT(fill.resolution_px.masked_select(far).max().item<double>(), further.beyond_hull_scale * kNetworkPixelPx / 3.0);
  const auto gap = (network - fill.extended).abs().masked_select(far);
  ASSERT_GT(gap.mean().item<double>(), 1.0);
  EXPECT_TRUE(((out - network).abs().masked_select(far) <= 0.005 * gap + 1e-4).all().item<bool>());
  EXPECT_TRUE(((out_further - fill.extended).abs().masked_select(far) <= 0.02 * gap + 1e-4).all().item<bool>());
  further.beyond_hull_scale = 0.0;
  EXPECT_THROW(further.validate(), io::ConfigError);
}

TEST(FineDetail, InvalidPixelsAndUntrustedSamplesChangeNothing) {
  const auto gt = wall_mm();
  const auto network = rippled(gt);
  data::Rng rng(5);
  const auto dense = data::sample_uniform(gt, kHeight * kWidth / 8, rng);
  FineDetailOptions options;
  // The left half is invalid: it keeps the network's depth.
  auto valid = torch::ones_like(gt, torch::kBool);
  valid.slice(2, 0, kWidth / 2).fill_(false);
  const auto out = blend(network, valid, dense, dense > 0, options);
  EXPECT_TRUE(torch::equal(out.slice(2, 0, kWidth / 2), network.slice(2, 0, kWidth / 2)));
  EXPECT_LT(mae(out.slice(2, kWidth / 2), gt.slice(2, kWidth / 2)), 0.3 * mae(network.slice(2, kWidth / 2), gt.slice(2, kWidth / 2)));
  // Samples not trusted (fewer than three left) or none at all: the depth comes back as it was.
  const auto all_valid = torch::ones_like(gt, torch::kBool);
  EXPECT_TRUE(torch::equal(blend(network, all_valid, dense, torch::zeros_like(valid), options),
                           network));
  const auto none = torch::zeros_like(gt);
  EXPECT_TRUE(torch::equal(blend(network, all_valid, none, none > 0, options), network));
  options.scale = 0.0;
  EXPECT_THROW(options.validate(), io::ConfigError);
}

}  // namespace
}  // namespace endoddc::pipeline

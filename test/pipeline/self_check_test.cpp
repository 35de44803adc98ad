#include "endoddc/pipeline/self_check.h"

#include <gtest/gtest.h>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "endoddc/io/config_error.h"
#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc::pipeline {
namespace {

torch::Tensor uniform_samples(int64_t height, int64_t width, int64_t count, uint64_t seed) {
  data::Rng rng(seed);
  const auto dense = torch::full({1, height, width}, 40.0f);
  return data::sample_uniform(dense, count, rng);
}

TEST(SelfCheckSplit, HoldsOutASpatiallyUniformShareAndKeepsTheRest) {
  const auto sparse = uniform_samples(256, 320, 2000, 1);
  const auto split = split_for_self_check(sparse, 0.1, 7);
  const auto samples = sparse > 0;
  // Held-out samples are samples; kept + held-out = all, with nothing else changed.
  EXPECT_TRUE((split.held & ~samples).sum().item<int64_t>() == 0);
  EXPECT_EQ(split.held.sum().item<int64_t>(), split.held_count);
  EXPECT_TRUE(torch::equal(split.kept_mm + sparse * split.held, sparse));
  // About a tenth (one per occupied cell of ~10 samples).
  EXPECT_GT(split.held_count, 120);
  EXPECT_LT(split.held_count, 260);
  // Spread over the frame: every 64x80 block of the 4x4 tiling holds some.
  for (int64_t by = 0; by < 4; ++by) {
    for (int64_t bx = 0; bx < 4; ++bx) {
      EXPECT_GT(split.held.slice(1, by * 64, by * 64 + 64).slice(2, bx * 80, bx * 80 + 80).sum().item<int64_t>(), 2)
          << by << "," << bx;
    }
  }
  // A function of the samples and the seed.
  EXPECT_TRUE(torch::equal(split_for_self_check(sparse, 0.1, 7).held, split.held));
  EXPECT_FALSE(torch::equal(split_for_self_check(sparse, 0.1, 8).held, split.held));
  // Clustered samples do not lose a tenth of the cluster: one per cell.
  auto clustered = torch::zeros({1, 256, 320});
  clustered.slice(1, 0, 20).slice(2, 0, 20).fill_(30.0f);
  clustered.index_put_({0, 200, 300}, 50.0f);
  const auto cluster_split = split_for_self_check(clustered, 0.1, 7);
  EXPECT_LT(cluster_split.held_count, 10);
  EXPECT_GE(cluster_split.held_count, 1);
  // Never everything: two samples far apart keep one.
  auto pair = torch::zeros({1, 64, 64});
  pair.index_put_({0, 1, 1}, 10.0f);
  pair.index_put_({0, 60, 60}, 20.0f);
  EXPECT_EQ(split_for_self_check(pair, 0.5, 1).held_count, 1);
  EXPECT_EQ(split_for_self_check(torch::zeros({1, 8, 8}), 0.1, 1).held_count, 0);
}

// A ToF grid measures the same pixels on every frame; its depths differ from frame to frame, and
// so does the held-out set, while a repeated frame repeats its split (a replay reproduces it).
TEST(SelfCheckSplit, AFixedPatternGivesADifferentHeldOutSetOnEveryFrame) {
  auto grid = torch::zeros({1, 120, 160});
  auto frame = [&](float offset_mm) {
    auto sparse = grid.clone();
    sparse.slice(1, 2, 120, 6).slice(2, 2, 160, 6).fill_(40.0f + offset_mm);  // 20 x 27 points
    return sparse;
  };
  const auto first = split_for_self_check(frame(0.0f), 0.1, 7);
  ASSERT_GE(first.held_count, 20);
  EXPECT_TRUE(torch::equal(split_for_self_check(frame(0.0f), 0.1, 7).held, first.held));
  auto ever_held = first.held.clone();
  int64_t differing = 0;
  for (int k = 1; k <= 20; ++k) {
    const auto next = split_for_self_check(frame(0.01f * k), 0.1, 7);
    EXPECT_EQ(next.held_count, first.held_count);  // one per cell, whatever the depths
    differing += torch::equal(next.held, first.held) ? 0 : 1;
    ever_held |= next.held;
  }
  EXPECT_EQ(differing, 20);
  // Over the sequence most grid points have been checked (each cell holds about ten).
  EXPECT_GT(ever_held.sum().item<int64_t>(), 20 * 27 / 2);
  // Below min_held_out, or disabled, the options' split keeps every sample.
  SelfCheckOptions options;
  options.enabled = true;
  options.seed = 7;
  options.min_held_out = first.held_count + 1;
  const auto none = split_for_self_check(frame(0.0f), options);
  EXPECT_EQ(none.held_count, 0);
  EXPECT_TRUE(torch::equal(none.kept_mm, frame(0.0f)));
  options.min_held_out = 5;
  EXPECT_TRUE(torch::equal(split_for_self_check(frame(0.0f), options).held, first.held));
}

TEST(SelfCheckMonitor, WarnsAfterFramesInARowOfAWorseNetwork) {
  SelfCheckMonitor monitor(3);
  SelfCheckResult worse;
  worse.checked = true;
  worse.model_worse = true;
  SelfCheckResult better = worse;
  better.model_worse = false;
  SelfCheckResult unchecked;
  monitor.add(worse);
  monitor.add(worse);
  monitor.add(unchecked);  // neither extends nor ends the run
  EXPECT_FALSE(monitor.warning());
  monitor.add(worse);
  EXPECT_TRUE(monitor.warning());
  EXPECT_EQ(monitor.worse_in_a_row(), 3);
  monitor.add(better);
  EXPECT_FALSE(monitor.warning());
  EXPECT_EQ(monitor.checked_frames(), 4);
  EXPECT_EQ(monitor.worse_frames(), 3);
}

TEST(SelfCheckOptions, AreValidatedAndReadFromTheSchema) {
  const auto options = pipeline_options_from_string(
      "model: tiny\nself_check:\n  enabled: true\n  holdout_fraction: 0.2\n  fallback: nearest\n", "test.yaml");
  EXPECT_TRUE(options.self_check.enabled);
  EXPECT_DOUBLE_EQ(options.self_check.holdout_fraction, 0.2);
  EXPECT_EQ(options.self_check.fallback, Fallback::kNearest);
  EXPECT_EQ(pipeline_options_from_string(pipeline_options_to_json(options), "json").self_check.fallback,
            Fallback::kNearest);
  EXPECT_THROW(pipeline_options_from_string("self_check: {fallback: nearest}\n", "t"), io::ConfigError);
  EXPECT_THROW(pipeline_options_from_string("self_check: {enabled: true, holdout_fraction: 0.9}\n", "t"),
               io::ConfigError);
  EXPECT_THROW(pipeline_options_from_string("self_check: {fallback: median}\n", "t"), io::ConfigError);
}

struct RenderedInput {
  CompletionInput input;
  torch::Tensor sparse;  // [1,H,W]
};

RenderedInput rendered_frame(uint64_t seed, int64_t frame) {
  const synthetic::SyntheticColon colon(synthetic::ColonSceneOptions{}, seed);
  synthetic::ColonRenderOptions render;
  render.height = 128;
  render.width = 160;
  const auto rendered = colon.render(colon.path_pose(synthetic::CameraPathOptions{}, frame), render);
  const auto sample = synthetic::to_depth_sample(rendered, "test");
  data::Rng rng(seed * 100 + static_cast<uint64_t>(frame));
  RenderedInput r;
  r.sparse = data::sample_uniform(sample.gt_depth_mm, 500, rng);
  r.input.image = torch::from_blob(const_cast<uint8_t*>(rendered.rgb.data()), {128, 160, 3}, torch::kUInt8).clone();
  r.input.K = rendered.K;
  r.input.sparse_depth_mm = r.sparse[0];
  return r;
}

// A network with random weights is a broken network: the self-check must say so, the monitor warn,
// and the nearest fallback publish the sensor's own fill instead. Its depth is judged as the
// network made it: the camera-resolution steps (the linear sample correction, the fine detail)
// carry even random weights past nearest fill at 500 points, and the check is of the network, not
// of the pipeline's repair of it (test/rostest/broken_network.yaml does the same).
TEST(SelfCheck, ABrokenNetworkTripsTheWarningAndTheFallback) {
  PipelineOptions options;
  options.sample_correction.enabled = false;
  options.fine_detail.enabled = false;
  options.model = "tiny";
  options.network_height = 128;
  options.network_width = 160;
  options.self_check.enabled = true;
  options.self_check.warn_after_frames = 3;
  torch::manual_seed(1);
  CompletionPipeline pipeline(options);
  SelfCheckMonitor monitor(options.self_check.warn_after_frames);
  CompletionResult first;
  for (int64_t f = 0; f < 3; ++f) {
    const auto frame = rendered_frame(5, f);
    const auto result = pipeline.complete(frame.input);
    if (f == 0) first = result;
    ASSERT_TRUE(result.self_check.checked);
    // The held-out samples are reported, and without a fallback the network's depth is published.
    ASSERT_TRUE(result.held_out.defined());
    EXPECT_EQ(result.held_out.sum().item<int64_t>(), 500 - result.sparse_used);
    EXPECT_TRUE((result.held_out & ~(frame.sparse[0] > 0)).sum().item<int64_t>() == 0);
    EXPECT_TRUE(torch::equal(result.network_depth_mm, result.depth_mm));
    EXPECT_GE(result.self_check.held_out, 30);
    EXPECT_TRUE(result.self_check.model_worse) << result.self_check.model_mae_mm << " vs "
                                                << result.self_check.nearest_mae_mm;
    EXPECT_FALSE(result.self_check.fallback_used);
    // The network was given the kept samples only.
    EXPECT_EQ(result.sparse_count, 500);
    EXPECT_LE(result.residual.count, 500 - result.self_check.held_out);
    monitor.add(result.self_check);
  }
  EXPECT_TRUE(monitor.warning());

  options.self_check.fallback = Fallback::kNearest;
  torch::manual_seed(1);
  CompletionPipeline guarded(options);
  const auto frame = rendered_frame(5, 0);
  const auto result = guarded.complete(frame.input);
  ASSERT_TRUE(result.self_check.fallback_used);
  // The network's own depth stays in the result: the same as the unguarded pipeline's.
  EXPECT_TRUE(torch::equal(result.network_depth_mm, first.depth_mm));
  EXPECT_TRUE(torch::equal(result.network_valid, first.valid));
  EXPECT_FALSE(torch::equal(result.depth_mm, result.network_depth_mm));
  const auto nearest = data::nearest_fill(frame.sparse)[0];
  EXPECT_TRUE(torch::allclose(result.depth_mm.masked_select(result.valid), nearest.masked_select(result.valid)));
  EXPECT_GT(result.valid.sum().item<int64_t>(), 128 * 160 * 9 / 10);
  // Off: nothing held out, no verdict.
  options.self_check = {};
  CompletionPipeline plain(options);
  const auto unchecked = plain.complete(frame.input);
  EXPECT_FALSE(unchecked.self_check.checked);
  EXPECT_EQ(unchecked.self_check.held_out, 0);
}

}  // namespace
}  // namespace endoddc::pipeline

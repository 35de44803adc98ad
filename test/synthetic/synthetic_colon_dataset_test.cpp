#include "endoddc/synthetic/synthetic_colon_dataset.h"

#include <cstring>
#include <set>

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"
#include "endoddc/data/random.h"
#include "endoddc/data/transforms.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::DepthInterpolation;
using data::EvalPreprocess;
using data::EvalPreprocessOptions;
using data::SampleProcessing;
using data::c3vd_camera;
using data::check_sample;
using data::collate;
using data::mix_seed;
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

uint64_t frame_hash(uint64_t h, const RenderedFrame& f) {
  auto add = [&h](const void* data, size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001B3ull;
  };
  add(f.rgb.data(), f.rgb.size());
  add(f.depth_mm.data(), f.depth_mm.size() * sizeof(float));
  return h;
}

bool same_frame(const RenderedFrame& a, const RenderedFrame& b) {
  return a.rgb == b.rgb && a.depth_mm == b.depth_mm;
}

// Without a randomization the dataset's frames are golden bytes (FNV-1a; like the renderer's own
// golden test it pins this platform's libm): datasets of the fixed setting stay reproducible.
// Each frame is its scene rendered with the options' fixed settings.
TEST(SyntheticColonDataset, UnsetRandomizationLeavesTheFramesUnchanged) {
  const SyntheticColonDataset ds(small_options());
  uint64_t h = 0xCBF29CE484222325ull;
  for (size_t i = 0; i < 6; ++i) h = frame_hash(h, ds.render(i));
  EXPECT_EQ(h, 0x3a107a23e3a041ccull);
  const auto colon = ds.scene(1);
  const auto direct = colon->render(colon->path_pose(ds.options().path, 1), ds.options().render,
                                    mix_seed(colon->seed(), 1000 + 1));
  EXPECT_TRUE(same_frame(ds.render(5), direct));
  EXPECT_EQ(ds.render_options(5).exposure, small_options().render.exposure);
}

SyntheticColonDatasetOptions randomized_options() {
  auto o = small_options();
  o.frames = 24;
  o.frames_per_sequence = 4;
  o.randomization = training_randomization();
  return o;
}

TEST(SyntheticColonDataset, RandomizedSequencesDrawTheirOwnSettings) {
  const SyntheticColonDataset a(randomized_options()), b(randomized_options());
  std::set<double> exposures;
  for (int64_t q = 0; q < 6; ++q) {
    const auto s = a.settings(q);
    // The settings are draw_settings() of the sequence's seed on the options' own.
    const auto expected = draw_settings(*a.options().randomization, {a.options().scene, a.options().render},
                                        sequence_settings_seed(a.options().seed, q));
    EXPECT_EQ(s.render.exposure, expected.render.exposure);
    EXPECT_EQ(s.scene.radius_mm, expected.scene.radius_mm);
    EXPECT_EQ(s.scene.texture, expected.scene.texture);
    EXPECT_TRUE(outside_ranges(*a.options().randomization, s).empty());
    EXPECT_EQ(s.render.height, 32);
    EXPECT_EQ(a.scene(q)->options().radius_mm, s.scene.radius_mm);
    exposures.insert(s.render.exposure);
  }
  EXPECT_EQ(exposures.size(), 6u);
  // Same seed, same bytes, in any reading order.
  for (size_t i : {23u, 0u, 9u}) EXPECT_TRUE(same_frame(a.render(i), b.render(i))) << i;
  // The frames of one sequence share its settings but not its exposure.
  EXPECT_NE(a.render_options(4).exposure, a.render_options(5).exposure);
  EXPECT_EQ(a.render_options(4).gamma, a.render_options(5).gamma);
  const double factor = frame_exposure_factor(*a.options().randomization, sequence_settings_seed(17, 1), 1);
  EXPECT_EQ(a.render_options(5).exposure, a.settings(1).render.exposure * factor);
  // Randomized frames differ from the fixed setting's.
  const SyntheticColonDataset fixed(small_options());
  EXPECT_FALSE(same_frame(a.render(0), fixed.render(0)));
  // The scene seeds are the fixed setting's: only the options of each scene are drawn.
  EXPECT_EQ(a.scene(1)->seed(), fixed.scene(1)->seed());
}

// A sequence's settings depend on the dataset seed and the sequence index only.
TEST(SyntheticColonDataset, SettingsDependOnlyOnSeedAndSequence) {
  auto small = randomized_options(), large = randomized_options();
  large.frames = 40;
  const SyntheticColonDataset a(small), b(large);
  for (int64_t q : {0, 3, 5}) {
    EXPECT_EQ(a.settings(q).render.exposure, b.settings(q).render.exposure);
    EXPECT_EQ(a.settings(q).scene.collapse, b.settings(q).scene.collapse);
    EXPECT_EQ(a.settings(q).render.lights.size(), b.settings(q).render.lights.size());
  }
  EXPECT_TRUE(same_frame(a.render(13), b.render(13)));
  auto other = randomized_options();
  other.seed = 18;
  EXPECT_NE(SyntheticColonDataset(other).settings(0).render.exposure, a.settings(0).render.exposure);
}

// A held-out setting applied to the dataset's own options: every sequence uses it, the image
// size and path stay.
TEST(SyntheticColonDataset, AppliesFixedHeldOutSettings) {
  const auto base = randomized_options();
  const auto o = with_fixed_settings(base, held_out(HeldOutSetting::kAll, {base.scene, base.render}));
  EXPECT_FALSE(o.randomization.has_value());
  SyntheticColonDataset ds(o);
  for (int64_t q : {0, 4}) {
    const auto s = ds.settings(q);
    EXPECT_EQ(s.scene.texture, TissueTexture::kGranular);
    EXPECT_EQ(s.render.auto_exposure.mode, AutoExposureMode::kPercentile);
    EXPECT_EQ(s.scene.collapse, 0.5);
    ASSERT_EQ(s.render.lights.size(), 1u);
    EXPECT_EQ(s.render.height, 32);
  }
  const auto s = ds.get(6);
  check_sample(s);
  EXPECT_EQ(s.rgb.sizes(), (std::vector<int64_t>{3, 32, 40}));
  EXPECT_GT((s.gt_depth_mm > 0).sum().item<int64_t>(), 32 * 40 / 2);
}

TEST(SyntheticColonDataset, RejectsABadRandomization) {
  auto o = randomized_options();
  o.randomization->gamma = {3.0, 2.0};
  EXPECT_THROW(SyntheticColonDataset{o}, DataError);
}

}  // namespace
}  // namespace endoddc::synthetic

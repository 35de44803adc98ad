#include "endoddc/pipeline/shipped_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <vector>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sensor_range.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/synthetic/scene_randomization.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "support/tf32_off.h"

namespace endoddc::pipeline {
namespace {

const std::filesystem::path kShippedFile = std::filesystem::path(ENDODDC_SOURCE_DIR) / "models/endoddc_cpu.safetensors";

struct UnseenFrame {
  CompletionInput input;
  torch::Tensor gt_mm;      // [H,W]
  torch::Tensor sparse_mm;  // [H,W], the input's samples
};

// A rendered scene of the training randomization with a seed no training run used
// (config/train/shipped.yaml: 43), and 500 uniform samples, the count the model was trained at.
UnseenFrame unseen_frame(uint64_t seed, int64_t pose = 3) {
  const auto settings = synthetic::draw_settings(synthetic::training_randomization(), {}, seed);
  const synthetic::SyntheticColon colon(settings.scene, seed);
  const auto rendered = colon.render(colon.path_pose(synthetic::CameraPathOptions{}, pose), settings.render, seed);
  const auto sample = synthetic::to_depth_sample(rendered, "unseen");
  data::Rng rng(seed);
  UnseenFrame frame;
  frame.sparse_mm = data::sample_uniform(sample.gt_depth_mm, 500, rng)[0];
  frame.input.image = torch::from_blob(const_cast<uint8_t*>(rendered.rgb.data()),
                                       {rendered.height, rendered.width, 3}, torch::kUInt8).clone();
  frame.input.K = rendered.K;
  frame.input.sparse_depth_mm = frame.sparse_mm;
  frame.gt_mm = sample.gt_depth_mm[0];
  return frame;
}

TEST(ShippedModel, TheLibraryCarriesTheRepositorysFile) {
  std::ifstream file(kShippedFile, std::ios::binary);
  ASSERT_TRUE(file) << kShippedFile;
  const std::vector<char> on_disk{std::istreambuf_iterator<char>(file), {}};
  const auto embedded = shipped_model_bytes();
  ASSERT_EQ(embedded.size, on_disk.size());
  EXPECT_TRUE(std::equal(on_disk.begin(), on_disk.end(), reinterpret_cast<const char*>(embedded.data)));
  EXPECT_LE(embedded.size, size_t{32} << 20);  // the repository's limit for the shipped file
}

TEST(ShippedModel, IsThePipelinesDefault) {
  CompletionPipeline pipeline{PipelineOptions{}};
  EXPECT_EQ(pipeline.model_name().rfind(kShippedModelName, 0), 0u) << pipeline.model_name();
  const auto loaded = load_shipped_model();
  EXPECT_EQ(pipeline.model_options().preset, loaded.model->options().preset);
  // The same tensors as the embedded file, by name.
  const auto a = pipeline.model()->named_parameters();
  const auto b = loaded.model->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& item : b) EXPECT_TRUE(torch::equal(a[item.key()], item.value())) << item.key();
}

// The file stores the options README "Training" converts it with (config/model/cpu_shipped.yaml:
// the linear pre-fill its last stage was trained with, 3 ConvGRU iterations, 1 trailing DDIM step),
// and the default pipeline runs exactly those.
TEST(ShippedModel, RunsTheOptionsItWasConvertedWith) {
  const auto expected = model::load_model_options(
      (std::filesystem::path(ENDODDC_SOURCE_DIR) / "config/model/cpu_shipped.yaml").string());
  EXPECT_EQ(expected.prefill, model::PrefillSource::kLinear);
  const auto loaded = load_shipped_model();
  EXPECT_EQ(model::model_options_to_json(loaded.model->options()), model::model_options_to_json(expected));
  CompletionPipeline pipeline{PipelineOptions{}};
  EXPECT_EQ(model::model_options_to_json(pipeline.model_options()), model::model_options_to_json(expected));
}

// A trained model, not random weights: on rendered scenes of seeds and settings it never saw, with
// the 500 points it was trained at, it completes depth far better than nearest fill at the pixels
// where neither has a sample. (A random or broken model is several times worse than nearest fill.)
TEST(ShippedModel, CompletesUnseenScenesBetterThanNearestFill) {
  CompletionPipeline pipeline{PipelineOptions{}};
  double model_sq = 0.0, nearest_sq = 0.0;
  int64_t count = 0;
  for (uint64_t scene = 0; scene < 3; ++scene) {
    const auto frame = unseen_frame(0xC0FFEE + scene);
    const auto& sparse = frame.sparse_mm;
    const auto result = pipeline.complete(frame.input);
    const auto nearest = data::nearest_fill(sparse.unsqueeze(0))[0];
    const auto& gt = frame.gt_mm;
    // Where the output is invalid its depth is 0 and counts as an error (as in the evaluator).
    const auto judged = (gt > 0) & (sparse == 0) & result.supported;
    model_sq += (result.depth_mm - gt).masked_select(judged).square().sum().item<double>();
    nearest_sq += (nearest - gt).masked_select(judged).square().sum().item<double>();
    count += judged.sum().item<int64_t>();
  }
  ASSERT_GT(count, 3 * 256 * 320 / 2);
  const double model_rmse = std::sqrt(model_sq / count), nearest_rmse = std::sqrt(nearest_sq / count);
  std::cout << "unseen scenes, 500 points: shipped model RMSE " << model_rmse << " mm, nearest fill "
            << nearest_rmse << " mm\n";
  EXPECT_LT(model_rmse, 0.8 * nearest_rmse);
}

// RMSE and MAE over every valid pixel of three unseen randomized scenes, as the evaluator judges
// them: the shipped model and the better of nearest fill and IP-Basic on the same samples.
struct Scores {
  double rmse = 0, mae = 0, best_rmse = 0, best_mae = 0;
};

Scores scores_for(CompletionPipeline& pipeline, data::SparsePattern pattern, int64_t count) {
  double sq[3] = {0, 0, 0}, abs[3] = {0, 0, 0};  // model, nearest, IP-Basic
  int64_t pixels = 0;
  for (uint64_t scene = 0; scene < 3; ++scene) {
    auto frame = unseen_frame(0xD15C + scene);
    data::SparseSamplerOptions base;
    base.pattern = pattern;
    data::DepthSample truth;
    truth.gt_depth_mm = frame.gt_mm.unsqueeze(0);
    truth.rgb = frame.input.image.permute({2, 0, 1}).to(torch::kFloat) / 255.0;
    data::Rng rng(scene);
    const auto sparse = data::simulate_sparse_depth(truth, data::sensor_for_count(base, count, 256, 320), rng);
    frame.input.sparse_depth_mm = sparse[0];
    const auto result = pipeline.complete(frame.input);
    data::IpBasicOptions ip;  // inverted about a depth beyond every sample, as the evaluator does
    ip.max_depth_mm = std::max(ip.max_depth_mm, 1.1 * sparse.max().item<double>() + 1.0);
    const torch::Tensor outputs[3] = {result.depth_mm, data::nearest_fill(sparse)[0], data::ip_basic_fill(sparse, ip)[0]};
    const auto judged = (frame.gt_mm > 0) & result.supported;
    for (int m = 0; m < 3; ++m) {
      const auto error = (outputs[m] - frame.gt_mm).masked_select(judged);
      sq[m] += error.square().sum().item<double>();
      abs[m] += error.abs().sum().item<double>();
    }
    pixels += judged.sum().item<int64_t>();
  }
  const auto n = static_cast<double>(pixels);
  Scores s{std::sqrt(sq[0] / n), abs[0] / n, std::sqrt(std::min(sq[1], sq[2]) / n), std::min(abs[1], abs[2]) / n};
  std::cout << data::to_string(pattern) << ", " << count << " points: model RMSE / MAE " << s.rmse << " / " << s.mae
            << " mm, better classical fill " << s.best_rmse << " / " << s.best_mae << " mm\n";
  return s;
}

// The product's floor (DESIGN.md §6) where the shipped model reaches it: from tens of ToF points to
// tens of thousands of stereo matches, on unseen scenes like its training data, it is better than
// the better classical fill in RMSE and in MAE.
TEST(ShippedModel, BeatsTheClassicalFillsFromTensToTensOfThousandsOfPointsAndForEveryPattern) {
  CompletionPipeline pipeline{PipelineOptions{}};
  const std::pair<data::SparsePattern, int64_t> cases[] = {{data::SparsePattern::kUniform, 50},
                                                           {data::SparsePattern::kGrid, 100},
                                                           {data::SparsePattern::kSpots, 2000},
                                                           {data::SparsePattern::kStereo, 20000}};
  for (const auto& [pattern, count] : cases) {
    const auto s = scores_for(pipeline, pattern, count);
    EXPECT_LT(s.rmse, s.best_rmse) << data::to_string(pattern) << " " << count;
    EXPECT_LT(s.mae, s.best_mae) << data::to_string(pattern) << " " << count;
  }
}

// Where most pixels are measured (50000 uniform points, 61 % of them) nearest fill is nearly exact
// and the network, at half the camera's resolution, cannot hold the samples' detail: the pipeline's
// camera-resolution steps (the sample correction, then the blend toward the samples' linear
// interpolation) carry the model past it; the network alone is far behind.
TEST(ShippedModel, BeatsNearestFillWhereMostPixelsAreMeasured) {
  CompletionPipeline pipeline{PipelineOptions{}};
  const auto s = scores_for(pipeline, data::SparsePattern::kUniform, 50000);
  EXPECT_LT(s.rmse, s.best_rmse);
  EXPECT_LT(s.mae, s.best_mae);
  PipelineOptions network_only;
  network_only.sample_correction.enabled = false;
  network_only.fine_detail.enabled = false;
  CompletionPipeline raw(network_only);
  const auto r = scores_for(raw, data::SparsePattern::kUniform, 50000);
  EXPECT_GT(r.mae, 1.5 * s.mae);
}

// The other half of the self-check's contract (self_check_test.cpp has a broken network trip it):
// a good network on data like its training data is not flagged.
TEST(ShippedModel, TheSelfCheckTrustsItOnScenesLikeItsTrainingData) {
  PipelineOptions options;
  options.self_check.enabled = true;
  options.self_check.warn_after_frames = 2;
  CompletionPipeline pipeline(options);
  SelfCheckMonitor monitor(options.self_check.warn_after_frames);
  for (uint64_t scene = 0; scene < 4; ++scene) {
    const auto result = pipeline.complete(unseen_frame(0xBEEF + scene, /*pose=*/2).input);
    ASSERT_TRUE(result.self_check.checked);
    std::cout << "scene " << scene << ": self-check MAE model " << result.self_check.model_mae_mm << " mm, nearest "
              << result.self_check.nearest_mae_mm << " mm at " << result.self_check.held_out << " samples\n";
    monitor.add(result.self_check);
    EXPECT_FALSE(monitor.warning());
  }
  EXPECT_LE(monitor.worse_frames(), 1);
}

// Reduced precision against fp32 on the same unseen frames, where both outputs are valid.
struct PrecisionGap {
  double median_mm = 0, p99_mm = 0;     // |reduced - fp32|
  double fp32_rmse_mm = 0, reduced_rmse_mm = 0;  // against the ground truth, off the samples
};

PrecisionGap precision_gap(const std::string& device, const std::string& precision) {
  PipelineOptions options;
  options.device = device;
  CompletionPipeline fp32(options);
  options.precision = precision;
  CompletionPipeline reduced(options);
  std::vector<torch::Tensor> gaps;
  double fp32_sq = 0, reduced_sq = 0;
  int64_t judged_count = 0;
  for (uint64_t scene = 0; scene < 3; ++scene) {
    const auto frame = unseen_frame(0xF00D + scene);
    const auto a = fp32.complete(frame.input), b = reduced.complete(frame.input);
    const auto both = a.valid & b.valid;
    gaps.push_back((b.depth_mm - a.depth_mm).abs().masked_select(both));
    const auto judged = both & (frame.gt_mm > 0) & (frame.sparse_mm == 0);
    fp32_sq += (a.depth_mm - frame.gt_mm).masked_select(judged).square().sum().item<double>();
    reduced_sq += (b.depth_mm - frame.gt_mm).masked_select(judged).square().sum().item<double>();
    judged_count += judged.sum().item<int64_t>();
  }
  const auto all = std::get<0>(torch::cat(gaps).sort());
  PrecisionGap gap;
  gap.median_mm = all[all.size(0) / 2].item<double>();
  gap.p99_mm = all[static_cast<int64_t>(0.99 * static_cast<double>(all.size(0) - 1))].item<double>();
  gap.fp32_rmse_mm = std::sqrt(fp32_sq / static_cast<double>(judged_count));
  gap.reduced_rmse_mm = std::sqrt(reduced_sq / static_cast<double>(judged_count));
  std::cout << precision << " on " << device << " vs fp32: |difference| median " << gap.median_mm << " mm, p99 "
            << gap.p99_mm << " mm; RMSE against the ground truth " << gap.reduced_rmse_mm << " vs "
            << gap.fp32_rmse_mm << " mm\n";
  return gap;
}

// The tolerance, in millimetres. What matters is that reduced precision adds nothing a user would
// notice to the model's own error (RMSE about 2.1 mm on these scenes): the RMSE may grow by at most
// 5 % (0.1 mm). Per pixel, bf16 keeps 8 significant bits, a relative step of 2^-8 = 0.4 %, so one
// rounding of a 25 mm depth is 0.1 mm: the median pixel may move by less than that one step, and
// the 99th percentile by ten (1 mm), where edges and the diffusion amplify it. fp16 keeps 11 bits,
// eight times finer: 0.02 and 0.25 mm. The output itself is float32 (DySPN runs in fp32), so the
// rounding of the layers before it averages out: the CPU's bf16 gave a median of 0.016 mm and a
// 99th percentile of 0.30 mm. A wrong fp32 island (quantiles, timesteps) moves depth by millimetres.
void expect_within_tolerance(const PrecisionGap& gap, const std::string& precision) {
  const bool bf16 = precision == "bf16";
  EXPECT_LE(gap.median_mm, bf16 ? 0.1 : 0.02) << precision;
  EXPECT_LE(gap.p99_mm, bf16 ? 1.0 : 0.25) << precision;
  EXPECT_LE(gap.reduced_rmse_mm, 1.05 * gap.fp32_rmse_mm) << precision;
}

TEST(ShippedModel, Bf16AddsAtMostAFractionOfAMillimetre) {
  // Skipped only where autocast itself cannot run bf16, never on an error inside the network.
  const auto obstacle = pipeline::autocast_obstacle(pipeline::Precision::kBf16, torch::kCPU);
  if (!obstacle.empty()) GTEST_SKIP() << "this libtorch's CPU autocast cannot run bf16: " << obstacle;
  expect_within_tolerance(precision_gap("cpu", "bf16"), "bf16");
}

TEST(ShippedModel, ReducedPrecisionAddsAtMostAFractionOfAMillimetre_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  // The fp32 reference in true float32 (TF32 convolutions would themselves round to 10 bits).
  const test::Tf32Off true_fp32;
  for (const std::string precision : {"bf16", "fp16"}) expect_within_tolerance(precision_gap("cuda", precision), precision);
}

}  // namespace
}  // namespace endoddc::pipeline

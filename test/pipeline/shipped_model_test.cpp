#include "endoddc/pipeline/shipped_model.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/scene_randomization.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/data/synthetic_colon.h"
#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc::pipeline {
namespace {

const std::filesystem::path kShippedFile = std::filesystem::path(ENDODDC_SOURCE_DIR) / "models/endoddc_cpu.safetensors";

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

// A trained model, not random weights: on rendered scenes of seeds and settings it never saw, with
// the 500 points it was trained at, it completes depth far better than nearest fill at the pixels
// where neither has a sample. (A random or broken model is several times worse than nearest fill.)
TEST(ShippedModel, CompletesUnseenScenesBetterThanNearestFill) {
  CompletionPipeline pipeline{PipelineOptions{}};
  double model_sq = 0.0, nearest_sq = 0.0;
  int64_t count = 0;
  const auto randomization = data::training_randomization();
  for (uint64_t scene = 0; scene < 3; ++scene) {
    const uint64_t seed = 0xC0FFEE + scene;  // not a training seed (config/train/shipped.yaml: 43)
    const auto settings = data::draw_settings(randomization, {}, seed);
    const data::SyntheticColon colon(settings.scene, seed);
    const auto rendered = colon.render(colon.path_pose(data::CameraPathOptions{}, 3), settings.render, seed);
    const auto sample = data::to_depth_sample(rendered, "unseen");
    data::Rng rng(seed);
    const auto sparse = data::sample_uniform(sample.gt_depth_mm, 500, rng)[0];
    CompletionInput input;
    input.image = torch::from_blob(const_cast<uint8_t*>(rendered.rgb.data()),
                                   {rendered.height, rendered.width, 3}, torch::kUInt8).clone();
    input.K = rendered.K;
    input.sparse_depth_mm = sparse;
    const auto result = pipeline.complete(input);
    const auto nearest = data::nearest_fill(sparse.unsqueeze(0))[0];
    const auto gt = sample.gt_depth_mm[0];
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

// The other half of the self-check's contract (self_check_test.cpp has a broken network trip it):
// a good network on data like its training data is not flagged.
TEST(ShippedModel, TheSelfCheckTrustsItOnScenesLikeItsTrainingData) {
  PipelineOptions options;
  options.self_check.enabled = true;
  options.self_check.warn_after_frames = 2;
  CompletionPipeline pipeline(options);
  SelfCheckMonitor monitor(options.self_check.warn_after_frames);
  const auto randomization = data::training_randomization();
  for (uint64_t scene = 0; scene < 4; ++scene) {
    const uint64_t seed = 0xBEEF + scene;
    const auto settings = data::draw_settings(randomization, {}, seed);
    const data::SyntheticColon colon(settings.scene, seed);
    const auto rendered = colon.render(colon.path_pose(data::CameraPathOptions{}, 2), settings.render, seed);
    const auto sample = data::to_depth_sample(rendered, "unseen");
    data::Rng rng(seed);
    CompletionInput input;
    input.image = torch::from_blob(const_cast<uint8_t*>(rendered.rgb.data()),
                                   {rendered.height, rendered.width, 3}, torch::kUInt8).clone();
    input.K = rendered.K;
    input.sparse_depth_mm = data::sample_uniform(sample.gt_depth_mm, 500, rng)[0];
    const auto result = pipeline.complete(input);
    ASSERT_TRUE(result.self_check.checked);
    std::cout << "scene " << scene << ": self-check MAE model " << result.self_check.model_mae_mm << " mm, nearest "
              << result.self_check.nearest_mae_mm << " mm at " << result.self_check.held_out << " samples\n";
    monitor.add(result.self_check);
    EXPECT_FALSE(monitor.warning());
  }
  EXPECT_LE(monitor.worse_frames(), 1);
}

}  // namespace
}  // namespace endoddc::pipeline

// Whole-model weights: round trip with the options in metadata, and clear errors for bad files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"

namespace endoddc::model {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("endoddc_model_weights_" + name)).string();
}

TEST(ModelWeights, RoundTripGivesTheSameDepth) {
  auto options = preset("tiny");
  options.diffusion.grid = diffusion::DiffusionGrid::kOfficial;
  options.seed = 5;
  torch::manual_seed(11);
  EndoDdc original(options);
  original->eval();
  const auto path = temp_path("round_trip.safetensors");
  save_model(path, original);

  auto loaded = load_model(path);
  EXPECT_TRUE(loaded.report.ok()) << loaded.report.summary();
  EXPECT_EQ(model_options_to_json(loaded.model->options()), model_options_to_json(options));
  const auto rgb = torch::randn({1, 3, 64, 64});
  const auto sparse = 50.0 * (torch::rand({1, 1, 64, 64}) < 0.02).to(torch::kFloat);
  EXPECT_TRUE(torch::equal(original->infer(rgb, sparse).depth_mm, loaded.model->infer(rgb, sparse).depth_mm));
  std::filesystem::remove(path);
}

TEST(ModelWeights, MismatchedArchitectureIsRejectedWithNames) {
  EndoDdc tiny(preset("tiny"));
  const auto path = temp_path("tiny.safetensors");
  save_model(path, tiny);
  const auto small = preset("small");
  try {
    load_model(path, &small);
    FAIL() << "expected a WeightsError";
  } catch (const io::WeightsError& e) {
    EXPECT_NE(std::string(e.what()).find("backbone.conv1_rgb.0.weight"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(ModelWeights, BareWeightsNeedExplicitOptions) {
  EndoDdc tiny(preset("tiny"));
  const auto path = temp_path("bare.safetensors");
  io::save_weights(path, *tiny, {});
  EXPECT_THROW(load_model(path), ConfigError);
  const auto options = preset("tiny");
  EXPECT_TRUE(load_model(path, &options).report.ok());
  std::filesystem::remove(path);
}

TEST(ModelWeights, TruncatedFileGivesAClearError) {
  EndoDdc tiny(preset("tiny"));
  const auto path = temp_path("truncated.safetensors");
  save_model(path, tiny);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  try {
    load_model(path);
    FAIL() << "expected a TensorFileError";
  } catch (const io::TensorFileError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace endoddc::model

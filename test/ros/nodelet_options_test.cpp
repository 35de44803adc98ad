// The nodelet's configuration through the core's schema: the shipped file parses, and bad values
// name their key.
#include "endoddc_ros/nodelet_options.h"

#include <gtest/gtest.h>

#include "endoddc/io/config_error.h"

namespace endoddc_ros {
namespace {

TEST(NodeletOptions, TheShippedConfigParsesToTheDefaults) {
  const auto options = load_nodelet_options(std::string(ENDODDC_SOURCE_DIR) + "/config/endoddc.yaml");
  const NodeletOptions defaults;
  EXPECT_EQ(nodelet_options_to_json(options), nodelet_options_to_json(defaults));
  EXPECT_TRUE(options.pipeline.self_check.enabled);  // on by default in the nodelet
  EXPECT_TRUE(options.pipeline.weights.empty() && options.pipeline.model.empty());  // the shipped model
  EXPECT_EQ(options.pipeline.threads, 2);
}

TEST(NodeletOptions, TheGpuConfigChangesOnlyThePipelinesSpeedKeys) {
  const auto gpu = load_nodelet_options(std::string(ENDODDC_SOURCE_DIR) + "/config/endoddc_gpu.yaml");
  EXPECT_EQ(gpu.pipeline.device, "cuda");
  EXPECT_EQ(gpu.pipeline.precision, "bf16");
  EXPECT_TRUE(gpu.pipeline.cuda_graphs);
  EXPECT_FALSE(gpu.pipeline.stage_timing);
  // Everything else is the shipped configuration's.
  auto expected = load_nodelet_options(std::string(ENDODDC_SOURCE_DIR) + "/config/endoddc.yaml");
  expected.pipeline.device = "cuda";
  expected.pipeline.precision = "bf16";
  expected.pipeline.cuda_graphs = true;
  expected.pipeline.stage_timing = false;
  EXPECT_EQ(nodelet_options_to_json(gpu), nodelet_options_to_json(expected));
}

TEST(NodeletOptions, BadValuesNameTheirKey) {
  auto expect_error = [](const std::string& yaml, const std::string& fragment) {
    try {
      nodelet_options_from_string(yaml, "test.yaml");
      ADD_FAILURE() << "accepted '" << yaml << "'";
    } catch (const endoddc::io::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("sparse_input: lidar\n", "sparse_input");
  expect_error("sync: {queue_size: 0}\n", "sync.queue_size");
  expect_error("output: {clip_min_m: 0.3, clip_max_m: 0.2}\n", "clip_min_m");
  expect_error("output: {cloud_stride: 0}\n", "cloud_stride");
  expect_error("pipeline: {precision: int8}\n", "precision");
  expect_error("pipeline: {weights: a.safetensors, model: tiny}\n", "exclude each other");
  expect_error("output: {colour: true}\n", "colour");  // unknown keys are errors
  const auto points = nodelet_options_from_string("sparse_input: points\nsync: {exact: true}\n", "t");
  EXPECT_EQ(points.sparse_input, SparseInput::kPoints);
  EXPECT_TRUE(points.sync.exact);
}

}  // namespace
}  // namespace endoddc_ros

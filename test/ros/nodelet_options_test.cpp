// The nodelet's configuration through the core's schema: the shipped file parses, and bad values
// name their key.
#include "endoddc_ros/nodelet_options.h"

#include <fstream>
#include <map>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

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

namespace endoddc_ros {
namespace {

std::string test_packages(const std::string& name) { return name == "endoddc" ? "/opt/ws/src/endoddc" : ""; }

TEST(NodeletOptions, WeightsAreAbsoluteOrInAPackageAndARelativePathIsRefusedWithTheReason) {
  EXPECT_EQ(resolve_weights_path("", test_packages), "");
  EXPECT_EQ(resolve_weights_path("/data/model.safetensors", test_packages), "/data/model.safetensors");
  EXPECT_EQ(resolve_weights_path("package://endoddc/models/m.safetensors", test_packages),
            "/opt/ws/src/endoddc/models/m.safetensors");
  EXPECT_EQ(resolve_weights_path("$(find endoddc)/models/m.safetensors", test_packages),
            "/opt/ws/src/endoddc/models/m.safetensors");
  for (const std::string relative : {"model.safetensors", "runs/out/model_last.safetensors", "./m.safetensors",
                                     "~/m.safetensors"}) {
    try {
      resolve_weights_path(relative, test_packages);
      ADD_FAILURE() << relative << " was accepted";
    } catch (const endoddc::io::ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("relative"), std::string::npos) << what;
      EXPECT_NE(what.find("working directory"), std::string::npos) << what;
      EXPECT_NE(what.find("package://"), std::string::npos) << what;
    }
  }
  try {
    resolve_weights_path("package://no_such_package/m.safetensors", test_packages);
    ADD_FAILURE() << "an unknown package was accepted";
  } catch (const endoddc::io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_package"), std::string::npos);
  }
}

// The README's parameter table (between its parameters markers) lists every key of the options
// schema with its default, and every private ROS parameter of the nodelet; nothing else.
std::vector<std::pair<std::string, std::string>> readme_rows(const std::string& section) {
  std::ifstream in(std::string(ENDODDC_SOURCE_DIR) + "/README.md");
  std::string line;
  bool inside = false;
  std::vector<std::pair<std::string, std::string>> rows;
  const std::regex row(R"(^\| `([^`]+)` \| ([^|]*)\|.*)");
  while (std::getline(in, line)) {
    if (line == "<!-- " + section + ":begin -->") inside = true;
    if (line == "<!-- " + section + ":end -->") inside = false;
    std::smatch m;
    if (inside && std::regex_match(line, m, row)) {
      std::string value = m[2].str();
      value.erase(value.find_last_not_of(' ') + 1);
      if (value.size() >= 2 && value.front() == '`' && value.back() == '`') value = value.substr(1, value.size() - 2);
      rows.emplace_back(m[1].str(), value);
    }
  }
  return rows;
}

void leaves(const nlohmann::json& node, const std::string& prefix, std::map<std::string, std::string>& out) {
  if (node.is_object()) {
    for (const auto& [key, child] : node.items()) leaves(child, prefix.empty() ? key : prefix + "." + key, out);
  } else {
    out[prefix] = node.dump();
  }
}

TEST(NodeletOptions, TheReadmeDocumentsEveryKeyWithItsDefaultAndInventsNone) {
  std::map<std::string, std::string> schema;
  leaves(nlohmann::json::parse(nodelet_options_to_json(NodeletOptions{})), "", schema);
  ASSERT_GT(schema.size(), 30u);
  const auto rows = readme_rows("nodelet-options");
  std::map<std::string, std::string> documented;
  for (const auto& [key, value] : rows) {
    EXPECT_TRUE(documented.emplace(key, value).second) << key << " is documented twice";
    const auto it = schema.find(key);
    if (it == schema.end()) {
      ADD_FAILURE() << "the README documents '" << key << "', which the options schema does not have";
    } else {
      EXPECT_EQ(value, it->second) << key << ": the README's default is not the schema's";
    }
  }
  for (const auto& [key, value] : schema) {
    EXPECT_TRUE(documented.count(key)) << "'" << key << "' (default " << value << ") is not in the README's table";
  }

  std::vector<std::string> ros_documented;
  for (const auto& [key, value] : readme_rows("nodelet-ros-parameters")) ros_documented.push_back("" + key);
  std::vector<std::string> expected;
  for (const auto& name : nodelet_ros_parameter_names()) expected.push_back("~" + name);
  EXPECT_EQ(ros_documented, expected) << "the README's table of private ROS parameters";
}

}  // namespace
}  // namespace endoddc_ros

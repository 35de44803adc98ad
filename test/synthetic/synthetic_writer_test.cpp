#include "endoddc/synthetic/synthetic_writer.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "data/temp_dir.h"
#include "endoddc/data/data_error.h"
#include "endoddc/data/h5_list_dataset.h"
#include "endoddc/data/image_folder_dataset.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::FolderFormat;
using data::H5ListDataset;
using data::ImageFolderDataset;
using data::SampleProcessing;
using data::write_folder_frame;
namespace {

using endoddc::test::TempDir;

SynthWriterOptions small(const std::string& out, SynthFormat format) {
  SynthWriterOptions o;
  o.out_dir = out;
  o.frames = 10;
  o.seed = 3;
  o.format = format;
  o.height = 24;
  o.width = 30;
  o.frames_per_sequence = 3;
  return o;
}

SampleProcessing raw() {
  SampleProcessing p;
  p.sparse.reset();
  return p;
}

TEST(SynthWriter, SplitCounts) {
  EXPECT_EQ(split_counts(10, {0.8, 0.1, 0.1}), (std::array<int64_t, 3>{8, 1, 1}));
  EXPECT_EQ(split_counts(1000, {0.8, 0.1, 0.1}), (std::array<int64_t, 3>{800, 100, 100}));
  EXPECT_EQ(split_counts(3, {1.0, 0.0, 0.0}), (std::array<int64_t, 3>{3, 0, 0}));
  EXPECT_THROW(parse_synth_format("png"), DataError);
}

TEST(SynthWriter, C3vdDatasetEqualsTheOnTheFlyDataset) {
  TempDir dir("synth_c3vd");
  const auto o = small(dir.path(), SynthFormat::kC3vd);
  const auto report = write_synthetic(o);
  EXPECT_EQ(report.split_frames, (std::array<int64_t, 3>{8, 1, 1}));
  EXPECT_TRUE(std::filesystem::exists(dir.file("train/seq_002/0001_depth.tiff")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("manifest.json")));
  for (DataSplit split : {DataSplit::kTrain, DataSplit::kVal, DataSplit::kTest}) {
    ImageFolderDataset files(dir.file(split_name(split)), FolderFormat::c3vd(), raw());
    SyntheticColonDataset live(synthetic_split_options(o, split), raw());
    ASSERT_EQ(files.size().value(), live.size().value()) << split_name(split);
    for (size_t i = 0; i < files.size().value(); ++i) {
      const auto a = files.get(i), b = live.get(i);
      EXPECT_TRUE(torch::equal(a.rgb, b.rgb));
      // Half a uint16 code, or one at the top of the range (write_folder_frame).
      EXPECT_LE((a.gt_depth_mm - b.gt_depth_mm).abs().max().item<float>(), 100.0 / 65535.0 + 1e-5);
      EXPECT_TRUE(torch::equal(a.gt_depth_mm > 0, b.gt_depth_mm > 0));
      EXPECT_EQ(a.K, b.K);
    }
  }
  // Splits never share scenes.
  EXPECT_NE(split_seed(3, DataSplit::kTrain), split_seed(3, DataSplit::kVal));
  // Same seed, same bytes on disk.
  TempDir again("synth_c3vd_again");
  auto o2 = o;
  o2.out_dir = again.path();
  write_synthetic(o2);
  std::ifstream f1(dir.file("train/seq_001/0002_color.png"), std::ios::binary);
  std::ifstream f2(again.file("train/seq_001/0002_color.png"), std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(f1), {}), std::string(std::istreambuf_iterator<char>(f2), {}));
}

TEST(SynthWriter, H5DatasetEqualsTheOnTheFlyDataset) {
  TempDir dir("synth_h5");
  const auto o = small(dir.path(), SynthFormat::kH5);
  write_synthetic(o);
  for (DataSplit split : {DataSplit::kTrain, DataSplit::kVal, DataSplit::kTest}) {
    H5ListDataset files(dir.file("split.json"), split_name(split), "", raw());
    SyntheticColonDataset live(synthetic_split_options(o, split), raw());
    ASSERT_EQ(files.size().value(), live.size().value());
    for (size_t i = 0; i < files.size().value(); ++i) {
      const auto a = files.get(i), b = live.get(i);
      EXPECT_TRUE(torch::equal(a.rgb, b.rgb));
      EXPECT_TRUE(torch::equal(a.gt_depth_mm, b.gt_depth_mm));
      EXPECT_EQ(a.K, b.K);
    }
  }
}

TEST(SynthWriter, SequenceWithPoses) {
  TempDir dir("synth_seq");
  auto o = small(dir.path(), SynthFormat::kC3vd);
  o.sequence = true;
  o.frames = 5;
  const auto report = write_synthetic(o);
  EXPECT_EQ(report.sequence_frames, 5);
  ImageFolderDataset frames(dir.file("sequence"), FolderFormat::c3vd(), raw());
  EXPECT_EQ(frames.size().value(), 5u);
  std::ifstream in(dir.file("sequence.json"));
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j.at("frames").size(), 5u);
  EXPECT_DOUBLE_EQ(j.at("frames")[1].at("stamp_s").get<double>(), 1.0 / 30.0);
  EXPECT_EQ(j.at("intrinsics").size(), 4u);
  // Consecutive poses are about one step apart.
  const auto p0 = j.at("frames")[0].at("pose").at("position_mm").get<std::vector<double>>();
  const auto p1 = j.at("frames")[1].at("pose").at("position_mm").get<std::vector<double>>();
  const double d = std::hypot(p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]);
  EXPECT_GT(d, 0.5);
  EXPECT_LT(d, 2.0);
}

TEST(SynthWriter, SettingsChoiceReachesEveryScene) {
  for (const auto& name : synth_settings_names()) EXPECT_EQ(synth_settings_name(parse_synth_settings(name)), name);
  EXPECT_THROW(parse_synth_settings("sunny"), DataError);

  TempDir dir("synth_settings");
  auto o = small(dir.path(), SynthFormat::kC3vd);
  const auto defaults = synthetic_split_options(o, DataSplit::kTest);
  EXPECT_FALSE(defaults.randomization.has_value());

  o.settings = parse_synth_settings("randomized");
  const auto randomized = synthetic_split_options(o, DataSplit::kTest);
  ASSERT_TRUE(randomized.randomization.has_value());
  SyntheticColonDataset drawn(randomized, raw());
  const auto training = training_randomization();
  EXPECT_TRUE(outside_ranges(training, drawn.settings(0)).empty());
  // Scenes draw their own settings: two sequences differ in at least their radius.
  EXPECT_NE(drawn.settings(0).scene.radius_mm, drawn.settings(1).scene.radius_mm);

  for (const auto h : held_out_settings()) {
    o.settings = {SynthSettings::kHeldOut, h};
    const auto held = synthetic_split_options(o, DataSplit::kTest);
    EXPECT_FALSE(held.randomization.has_value());
    SyntheticColonDataset fixed(held, raw());
    // Every scene lies outside the training ranges, and all scenes share the one setting.
    EXPECT_FALSE(outside_ranges(training, fixed.settings(0)).empty()) << held_out_name(h);
    EXPECT_EQ(outside_ranges(training, fixed.settings(0)), outside_ranges(training, fixed.settings(2)));
    // The image size and intrinsics stay the writer's.
    EXPECT_EQ(held.render.height, o.height);
    EXPECT_EQ(held.render.width, o.width);
  }

  o.settings = parse_synth_settings("tissue");
  write_synthetic(o);
  std::ifstream manifest(dir.file("manifest.json"));
  EXPECT_EQ(nlohmann::json::parse(manifest).at("settings"), "tissue");
}

TEST(SynthWriter, BadOptions) {
  auto o = small("", SynthFormat::kC3vd);
  EXPECT_THROW(write_synthetic(o), DataError);
  TempDir dir("synth_bad");
  o = small(dir.path(), SynthFormat::kC3vd);
  o.split_fractions = {0.5, 0.1, 0.1};
  EXPECT_THROW(write_synthetic(o), DataError);
}

}  // namespace
}  // namespace endoddc::synthetic

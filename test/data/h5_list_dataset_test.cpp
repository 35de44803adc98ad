#include "endoddc/data/h5_list_dataset.h"

#include <gtest/gtest.h>

#include "data/temp_dir.h"
#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

using endoddc::test::TempDir;

DepthSample make_sample(int64_t h, int64_t w) {
  DepthSample s;
  s.rgb = torch::randint(0, 256, {3, h, w}, torch::kFloat32).div_(255.0f);
  s.gt_depth_mm = torch::rand({1, h, w}) * 100.0f;
  s.gt_depth_mm[0][1][2] = 0.0f;
  s.sparse_depth_mm = torch::zeros_like(s.gt_depth_mm);
  s.K = {12.5, 13.5, 4.25, 3.75};
  return s;
}

std::string problem_of(const std::function<void()>& f, const std::string& path) {
  try {
    f();
  } catch (const DataError& e) {
    EXPECT_EQ(e.path(), path) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    return e.problem();
  }
  ADD_FAILURE() << "no DataError for " << path;
  return "";
}

TEST(H5ListDataset, RoundTripThroughTheSplitFile) {
  TempDir dir("h5_roundtrip");
  torch::manual_seed(1);
  std::vector<DepthSample> written;
  std::map<std::string, std::vector<std::string>> splits;
  for (int i = 0; i < 4; ++i) {
    written.push_back(make_sample(9, 12));
    const std::string rel = "frames/" + std::to_string(i) + ".h5";
    write_h5_frame(dir.file(rel), written.back());
    splits[i < 3 ? "train" : "test"].push_back(rel);
  }
  write_split_json(dir.file("split.json"), splits);
  SampleProcessing raw;
  raw.sparse.reset();
  H5ListDataset train(dir.file("split.json"), "train", "", raw);
  H5ListDataset test(dir.file("split.json"), "test", "", raw);
  H5ListDataset val(dir.file("split.json"), "val", "", raw);
  ASSERT_EQ(train.size().value(), 3u);
  ASSERT_EQ(test.size().value(), 1u);
  EXPECT_EQ(val.size().value(), 0u);
  for (size_t i = 0; i < 3; ++i) {
    const auto s = train.get(i);
    EXPECT_TRUE(torch::equal(s.rgb, written[i].rgb));
    EXPECT_TRUE(torch::equal(s.gt_depth_mm, written[i].gt_depth_mm));
    EXPECT_EQ(s.K, written[i].K);
    EXPECT_EQ(s.id, dir.file("frames/" + std::to_string(i) + ".h5"));
  }
  EXPECT_TRUE(torch::equal(test.get(0).gt_depth_mm, written[3].gt_depth_mm));
}

TEST(H5ListDataset, ReadsReferenceFilesWithoutIntrinsics) {
  TempDir dir("h5_reference");
  // The reference layout: rgb uint8 3xHxW, depth float64 HxW, nothing else.
  auto rgb = torch::randint(0, 256, {3, 27, 36}).to(torch::kUInt8);
  auto depth = torch::rand({27, 36}, torch::kFloat64) * 100.0;
  write_h5_tensors(dir.file("ref.h5"), {{"rgb", rgb}, {"depth", depth}});
  const auto s = read_h5_frame(dir.file("ref.h5"));
  EXPECT_TRUE(torch::equal(s.rgb, rgb.to(torch::kFloat32) / 255.0f));
  EXPECT_TRUE(torch::allclose(s.gt_depth_mm[0], depth.to(torch::kFloat32)));
  EXPECT_EQ(s.K, c3vd_camera().at_size(36, 27));
  // Depth stored as 1xHxW is accepted too.
  write_h5_tensors(dir.file("ref3.h5"), {{"rgb", rgb}, {"depth", depth.unsqueeze(0).to(torch::kFloat32)}});
  EXPECT_TRUE(torch::allclose(read_h5_frame(dir.file("ref3.h5")).gt_depth_mm, s.gt_depth_mm));
}

TEST(H5ListDataset, MalformedFilesGiveErrorsNamingFileAndProblem) {
  TempDir dir("h5_errors");
  const auto rgb = torch::zeros({3, 4, 5}, torch::kUInt8);
  const auto depth = torch::ones({4, 5});
  auto problem = [&](const std::string& name, const std::vector<std::pair<std::string, torch::Tensor>>& ds) {
    write_h5_tensors(dir.file(name), ds);
    return problem_of([&] { read_h5_frame(dir.file(name)); }, dir.file(name));
  };
  EXPECT_NE(problem("no_rgb.h5", {{"depth", depth}}).find("no dataset 'rgb'"), std::string::npos);
  EXPECT_NE(problem("no_depth.h5", {{"rgb", rgb}}).find("no dataset 'depth'"), std::string::npos);
  EXPECT_NE(problem("float_rgb.h5", {{"rgb", rgb.to(torch::kFloat32)}, {"depth", depth}}).find("uint8"), std::string::npos);
  EXPECT_NE(problem("hwc.h5", {{"rgb", rgb.permute({1, 2, 0}).contiguous()}, {"depth", depth}}).find("3xHxW"),
            std::string::npos);
  EXPECT_NE(problem("size.h5", {{"rgb", rgb}, {"depth", torch::ones({4, 6})}}).find("4x6"), std::string::npos);
  EXPECT_NE(problem("int_depth.h5", {{"rgb", rgb}, {"depth", torch::ones({4, 5}, torch::kInt64)}}).find("floating"),
            std::string::npos);
  EXPECT_NE(problem("bad_k.h5", {{"rgb", rgb}, {"depth", depth}, {"intrinsics", torch::ones({3}, torch::kFloat64)}})
                .find("intrinsics"),
            std::string::npos);

  EXPECT_NE(problem_of([&] { read_h5_frame(dir.file("missing.h5")); }, dir.file("missing.h5")).find("not found"),
            std::string::npos);
  endoddc::test::write_text(dir.file("text.h5"), "not hdf5 at all");
  EXPECT_NE(problem_of([&] { read_h5_frame(dir.file("text.h5")); }, dir.file("text.h5")).find("not an HDF5"),
            std::string::npos);
  // Truncated: a real file cut in half.
  DepthSample big;
  big.rgb = torch::rand({3, 64, 80});
  big.gt_depth_mm = torch::rand({1, 64, 80});
  big.sparse_depth_mm = torch::zeros({1, 64, 80});
  write_h5_frame(dir.file("cut.h5"), big);
  endoddc::test::truncate_file(dir.file("cut.h5"), std::filesystem::file_size(dir.file("cut.h5")) / 2);
  problem_of([&] { read_h5_frame(dir.file("cut.h5")); }, dir.file("cut.h5"));
  // And through the dataset: get() names the listed file.
  write_split_json(dir.file("split.json"), {{"train", {"cut.h5"}}});
  H5ListDataset ds(dir.file("split.json"), "train");
  problem_of([&] { ds.get(0); }, dir.file("cut.h5"));
}

TEST(H5ListDataset, MalformedSplitFiles) {
  TempDir dir("h5_split");
  EXPECT_NE(problem_of([&] { H5ListDataset(dir.file("none.json"), "train"); }, dir.file("none.json")).find("not found"),
            std::string::npos);
  endoddc::test::write_text(dir.file("broken.json"), "{\"train\": [");
  EXPECT_NE(problem_of([&] { H5ListDataset(dir.file("broken.json"), "train"); }, dir.file("broken.json")).find("malformed JSON"),
            std::string::npos);
  endoddc::test::write_text(dir.file("nokey.json"), "{\"val\": []}");
  EXPECT_NE(problem_of([&] { H5ListDataset(dir.file("nokey.json"), "train"); }, dir.file("nokey.json")).find("no split 'train'"),
            std::string::npos);
  endoddc::test::write_text(dir.file("entry.json"), "{\"train\": [{\"file\": \"a.h5\"}]}");
  EXPECT_NE(problem_of([&] { H5ListDataset(dir.file("entry.json"), "train"); }, dir.file("entry.json")).find("entry 0"),
            std::string::npos);
}

}  // namespace
}  // namespace endoddc::data

#include "endoddc/data/image_folder_dataset.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "data/temp_dir.h"
#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

using endoddc::test::TempDir;

// A sample with a depth ramp over (0, 100) mm, an invalid corner and 8-bit-exact colours.
DepthSample make_sample(int64_t h, int64_t w, double max_mm = 99.0) {
  DepthSample s;
  s.rgb = torch::randint(0, 256, {3, h, w}, torch::kFloat32).div_(255.0f);
  s.gt_depth_mm = torch::linspace(0.5, max_mm, h * w).view({1, h, w}).to(torch::kFloat32);
  s.gt_depth_mm[0][0][0] = 0.0f;
  s.sparse_depth_mm = torch::zeros_like(s.gt_depth_mm);
  s.K = {100, 100, w / 2.0, h / 2.0};
  return s;
}

std::string expect_data_error(const std::function<void()>& f, const std::string& path) {
  try {
    f();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_EQ(e.path(), path);
    return e.problem();
  }
  ADD_FAILURE() << "no DataError for " << path;
  return "";
}

TEST(ImageFolderDataset, C3vdRoundTrip) {
  TempDir dir("folder_c3vd");
  const auto fmt = FolderFormat::c3vd();
  torch::manual_seed(0);
  std::vector<DepthSample> written;
  for (int i = 0; i < 3; ++i) {
    written.push_back(make_sample(27, 36));
    write_folder_frame(dir.file("seq_a/000" + std::to_string(i)), written.back(), fmt);
  }
  SampleProcessing raw;
  raw.sparse.reset();
  ImageFolderDataset ds(dir.path(), fmt, raw);
  ASSERT_EQ(ds.size().value(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(ds.files(i).first, dir.file("seq_a/000" + std::to_string(i) + "_color.png"));
    EXPECT_EQ(ds.files(i).second, dir.file("seq_a/000" + std::to_string(i) + "_depth.tiff"));
    const auto s = ds.get(i);
    EXPECT_TRUE(torch::equal(s.rgb, written[i].rgb));
    // uint16 quantisation: half a code of 100 / 65535 mm.
    EXPECT_LE((s.gt_depth_mm - written[i].gt_depth_mm).abs().max().item<float>(), 0.5 * 100.0 / 65535.0 + 1e-5);
    EXPECT_EQ(s.gt_depth_mm[0][0][0].item<float>(), 0.0f);
    EXPECT_EQ(s.K, c3vd_camera().at_size(36, 27));
    EXPECT_TRUE(torch::all(s.sparse_depth_mm == 0).item<bool>());
  }
}

TEST(ImageFolderDataset, C3vdCodesZeroAnd65535AreInvalid) {
  TempDir dir("folder_codes");
  auto fmt = FolderFormat::c3vd();
  auto s = make_sample(4, 5);
  write_folder_frame(dir.file("0000"), s, fmt);
  // Re-encode with the raw codes 0, 1, 65534 and 65535 through the 16-bit PNG variant of the
  // reader (same decoding rule).
  FolderFormat png = fmt;
  png.depth_suffix = "_depth.png";
  png.mm_per_unit = 1.0;
  png.max_value_invalid = false;
  auto codes = torch::zeros({1, 4, 5});
  codes[0][0][1] = 1.0f;
  codes[0][0][2] = 65534.0f;
  codes[0][0][3] = 65535.0f;
  codes[0][0][4] = 32768.0f;
  DepthSample c = s;
  c.gt_depth_mm = codes;
  write_folder_frame(dir.file("0001"), c, png);
  std::filesystem::rename(dir.file("0001_depth.png"), dir.file("0001_depth.tiff"));
  const auto d = read_folder_frame(dir.file("0001_color.png"), dir.file("0001_depth.tiff"), fmt).gt_depth_mm;
  EXPECT_EQ(d[0][0][0].item<float>(), 0.0f);
  EXPECT_NEAR(d[0][0][1].item<float>(), 100.0 / 65535.0, 1e-7);
  EXPECT_NEAR(d[0][0][2].item<float>(), 65534.0 * 100.0 / 65535.0, 1e-4);
  EXPECT_EQ(d[0][0][3].item<float>(), 0.0f);
  EXPECT_NEAR(d[0][0][4].item<float>(), 32768.0 * 100.0 / 65535.0, 1e-4);
}

TEST(ImageFolderDataset, StereomisPresetReads8And16BitMillimetres) {
  TempDir dir("folder_stereomis");
  auto fmt = FolderFormat::stereomis();
  auto s = make_sample(8, 10, 240.0);
  s.gt_depth_mm = s.gt_depth_mm.round();  // whole millimetres survive both bit depths
  write_folder_frame(dir.file("P1_seq/0000"), s, fmt);
  fmt.write_bits = 8;
  write_folder_frame(dir.file("P2_seq/0000"), s, fmt);
  ImageFolderDataset ds(dir.path(), FolderFormat::stereomis());
  ASSERT_EQ(ds.size().value(), 2u);
  const auto p1 = ds.get(0), p2 = ds.get(1);
  EXPECT_TRUE(torch::equal(p1.gt_depth_mm, s.gt_depth_mm));
  EXPECT_TRUE(torch::equal(p2.gt_depth_mm, s.gt_depth_mm));
  EXPECT_EQ(p1.K, stereomis_p1_camera().at_size(10, 8));
  EXPECT_EQ(p2.K, stereomis_camera().at_size(10, 8));
  // The default processing draws the reference's 500 points (all 79 valid ones here).
  EXPECT_EQ((p1.sparse_depth_mm > 0).sum().item<int64_t>(), 79);
}

TEST(ImageFolderDataset, WriterKeepsTheTopOfTheRangeAndRejectsBeyond) {
  TempDir dir("folder_range");
  auto s = make_sample(4, 4);
  s.gt_depth_mm[0][1][1] = 100.0f;  // rounds to 65535, which C3VD reserves for invalid
  write_folder_frame(dir.file("top"), s, FolderFormat::c3vd());
  const auto back = read_folder_frame(dir.file("top_color.png"), dir.file("top_depth.tiff"), FolderFormat::c3vd());
  EXPECT_NEAR(back.gt_depth_mm[0][1][1].item<float>(), 65534.0 * 100.0 / 65535.0, 1e-4);
  const auto deep = make_sample(4, 4, 120.0);
  expect_data_error([&] { write_folder_frame(dir.file("0000"), deep, FolderFormat::c3vd()); }, dir.file("0000_depth.tiff"));
}

TEST(ImageFolderDataset, ErrorsNameTheFileAndTheProblem) {
  TempDir dir("folder_errors");
  const auto fmt = FolderFormat::c3vd();
  const auto s = make_sample(16, 20);
  write_folder_frame(dir.file("good/0000"), s, fmt);

  EXPECT_NE(expect_data_error([&] { ImageFolderDataset(dir.file("nowhere"), fmt); }, dir.file("nowhere")).find("not a folder"),
            std::string::npos);
  std::filesystem::create_directories(dir.file("empty"));
  EXPECT_NE(expect_data_error([&] { ImageFolderDataset(dir.file("empty"), fmt); }, dir.file("empty")).find("no frames"),
            std::string::npos);

  // Colour without its depth partner.
  write_folder_frame(dir.file("orphan/0000"), s, fmt);
  std::filesystem::remove(dir.file("orphan/0000_depth.tiff"));
  EXPECT_NE(expect_data_error([&] { ImageFolderDataset(dir.file("orphan"), fmt); }, dir.file("orphan/0000_depth.tiff"))
                .find("missing depth"),
            std::string::npos);

  // Truncated colour PNG and truncated depth TIFF.
  write_folder_frame(dir.file("cut/0000"), s, fmt);
  endoddc::test::truncate_file(dir.file("cut/0000_color.png"), 60);
  ImageFolderDataset cut(dir.file("cut"), fmt);
  EXPECT_NE(expect_data_error([&] { cut.get(0); }, dir.file("cut/0000_color.png")).find("cannot be decoded"),
            std::string::npos);
  write_folder_frame(dir.file("cut2/0000"), s, fmt);
  endoddc::test::truncate_file(dir.file("cut2/0000_depth.tiff"), 100);
  ImageFolderDataset cut2(dir.file("cut2"), fmt);
  expect_data_error([&] { cut2.get(0); }, dir.file("cut2/0000_depth.tiff"));

  // Not an image at all.
  std::filesystem::create_directories(dir.file("text"));
  endoddc::test::write_text(dir.file("text/0000_color.png"), "hello");
  endoddc::test::write_text(dir.file("text/0000_depth.tiff"), "world");
  ImageFolderDataset text(dir.file("text"), fmt);
  expect_data_error([&] { text.get(0); }, dir.file("text/0000_color.png"));

  // 8-bit depth where C3VD needs 16-bit.
  auto eight = fmt;
  eight.write_bits = 8;
  eight.mm_per_unit = 1.0;
  eight.max_value_invalid = false;
  write_folder_frame(dir.file("eight/0000"), s, eight);
  EXPECT_NE(expect_data_error([&] { read_folder_frame(dir.file("eight/0000_color.png"), dir.file("eight/0000_depth.tiff"), fmt); },
                              dir.file("eight/0000_depth.tiff"))
                .find("16-bit"),
            std::string::npos);

  // Colour and depth of different sizes.
  write_folder_frame(dir.file("size/0000"), s, fmt);
  write_folder_frame(dir.file("size/0001"), make_sample(8, 10), fmt);
  std::filesystem::copy_file(dir.file("size/0001_depth.tiff"), dir.file("size/0000_depth.tiff"),
                             std::filesystem::copy_options::overwrite_existing);
  EXPECT_NE(expect_data_error([&] { read_folder_frame(dir.file("size/0000_color.png"), dir.file("size/0000_depth.tiff"), fmt); },
                              dir.file("size/0000_depth.tiff"))
                .find("10x8"),
            std::string::npos);
}

}  // namespace
}  // namespace endoddc::data

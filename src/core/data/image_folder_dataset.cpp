#include "endoddc/data/image_folder_dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include <opencv2/imgcodecs.hpp>

#include "endoddc/data/data_error.h"
#include "image_codec.h"

namespace fs = std::filesystem;

namespace endoddc::data {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

int bits_of(const cv::Mat& m) {
  switch (m.depth()) {
    case CV_8U:
      return 8;
    case CV_16U:
      return 16;
    default:
      return 0;
  }
}

}  // namespace

FolderFormat FolderFormat::c3vd() {
  FolderFormat f;
  f.name = "c3vd";
  f.color_suffix = "_color.png";
  f.depth_suffix = "_depth.tiff";
  f.mm_per_unit = 100.0 / 65535.0;
  f.depth_bits = {16};
  f.max_value_invalid = true;
  f.write_bits = 16;
  f.camera = c3vd_camera();
  return f;
}

FolderFormat FolderFormat::stereomis() {
  FolderFormat f;
  f.name = "stereomis";
  f.color_suffix = "_color.png";
  f.depth_suffix = "_depth.png";
  f.mm_per_unit = 1.0;
  f.depth_bits = {8, 16};
  f.max_value_invalid = false;
  f.write_bits = 16;
  f.camera = stereomis_camera();
  f.camera_by_path = {{"P1", stereomis_p1_camera()}};
  return f;
}

const CameraPreset& FolderFormat::camera_for(const std::string& path) const {
  for (const auto& [substring, preset] : camera_by_path) {
    if (path.find(substring) != std::string::npos) return preset;
  }
  return camera;
}

DepthSample read_folder_frame(const std::string& color_path, const std::string& depth_path,
                              const FolderFormat& format) {
  DepthSample s;
  s.rgb = read_rgb_png(color_path);
  const int64_t h = s.rgb.size(1), w = s.rgb.size(2);

  const cv::Mat raw = read_image(depth_path, cv::IMREAD_UNCHANGED);
  if (raw.channels() != 1) {
    throw DataError(depth_path, "depth image must have 1 channel, has " + std::to_string(raw.channels()));
  }
  const int bits = bits_of(raw);
  if (std::find(format.depth_bits.begin(), format.depth_bits.end(), bits) == format.depth_bits.end()) {
    std::string allowed;
    for (int b : format.depth_bits) allowed += (allowed.empty() ? "" : " or ") + std::to_string(b);
    throw DataError(depth_path, "depth image must be unsigned " + allowed + "-bit for the " + format.name +
                                    " format, is " + (bits ? std::to_string(bits) + "-bit" : "not an unsigned integer image"));
  }
  if (raw.rows != h || raw.cols != w) {
    throw DataError(depth_path, "depth is " + std::to_string(raw.cols) + "x" + std::to_string(raw.rows) +
                                    " but " + color_path + " is " + std::to_string(w) + "x" + std::to_string(h));
  }
  cv::Mat values;
  raw.convertTo(values, CV_32F);
  const float max_code = static_cast<float>((1 << bits) - 1);
  s.gt_depth_mm = torch::zeros({1, h, w}, torch::kFloat32);
  float* d = s.gt_depth_mm.data_ptr<float>();
  for (int y = 0; y < raw.rows; ++y) {
    const float* row = values.ptr<float>(y);
    for (int x = 0; x < raw.cols; ++x) {
      const float v = row[x];
      const bool invalid = v == 0.0f || (format.max_value_invalid && v == max_code);
      d[y * w + x] = invalid ? 0.0f : static_cast<float>(v * format.mm_per_unit);
    }
  }
  s.sparse_depth_mm = torch::zeros_like(s.gt_depth_mm);
  s.K = format.camera_for(color_path).at_size(w, h);
  s.id = color_path;
  return s;
}

void write_folder_frame(const std::string& prefix, const DepthSample& sample, const FolderFormat& format) {
  check_sample(sample);
  if (format.write_bits != 8 && format.write_bits != 16) {
    throw DataError(prefix + format.depth_suffix, "write_bits must be 8 or 16");
  }
  const std::string color_path = prefix + format.color_suffix;
  const std::string depth_path = prefix + format.depth_suffix;
  std::error_code ec;
  const auto parent = fs::path(prefix).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) throw DataError(parent.string(), "cannot create folder: " + ec.message());

  write_rgb_png(color_path, sample.rgb);

  const auto depth = sample.gt_depth_mm.to(torch::kCPU).contiguous();
  const int h = static_cast<int>(depth.size(1)), w = static_cast<int>(depth.size(2));
  const double max_code = static_cast<double>((1 << format.write_bits) - 1);
  const double max_valid_code = format.max_value_invalid ? max_code - 1.0 : max_code;
  cv::Mat codes(h, w, format.write_bits == 16 ? CV_16U : CV_8U);
  const float* d = depth.data_ptr<float>();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double mm = d[y * w + x];
      double code = 0.0;
      if (std::isfinite(mm) && mm > 0.0) {
        code = std::max(1.0, std::round(mm / format.mm_per_unit));
        // The top of the range (e.g. exactly 100 mm for C3VD) rounds onto the invalid code; one
        // code of error keeps it valid.
        if (code == max_valid_code + 1.0) code = max_valid_code;
        if (code > max_valid_code) {
          throw DataError(depth_path, "depth " + std::to_string(mm) + " mm at (" + std::to_string(x) + ", " +
                                          std::to_string(y) + ") exceeds what the " + format.name +
                                          " format stores (" + std::to_string(max_valid_code * format.mm_per_unit) +
                                          " mm)");
        }
      }
      if (format.write_bits == 16) {
        codes.at<uint16_t>(y, x) = static_cast<uint16_t>(code);
      } else {
        codes.at<uint8_t>(y, x) = static_cast<uint8_t>(code);
      }
    }
  }
  write_image(depth_path, codes);
}

ImageFolderDataset::ImageFolderDataset(const std::string& root, FolderFormat format, SampleProcessing processing)
    : format_(std::move(format)), processing_(std::move(processing)) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw DataError(root, "not a folder");
  std::vector<std::string> colours;
  for (fs::recursive_directory_iterator it(root, fs::directory_options::follow_directory_symlink, ec), end;
       it != end && !ec; it.increment(ec)) {
    if (it->is_regular_file(ec) && ends_with(it->path().filename().string(), format_.color_suffix)) {
      colours.push_back(it->path().string());
    }
  }
  if (ec) throw DataError(root, "cannot list folder: " + ec.message());
  std::sort(colours.begin(), colours.end());
  for (const auto& c : colours) {
    const std::string depth = c.substr(0, c.size() - format_.color_suffix.size()) + format_.depth_suffix;
    if (!fs::exists(depth, ec)) throw DataError(depth, "missing depth image for " + c);
    pairs_.emplace_back(c, depth);
  }
  if (pairs_.empty()) {
    throw DataError(root, "no frames (no file ending in '" + format_.color_suffix + "' found)");
  }
}

DepthSample ImageFolderDataset::get(size_t index) {
  const auto& [colour, depth] = files(index);
  return processing_.apply(read_folder_frame(colour, depth, format_), index, epoch_);
}

torch::optional<size_t> ImageFolderDataset::size() const { return pairs_.size(); }

const std::pair<std::string, std::string>& ImageFolderDataset::files(size_t index) const {
  TORCH_CHECK(index < pairs_.size(), "ImageFolderDataset: index ", index, " out of range (size ", pairs_.size(), ")");
  return pairs_[index];
}

}  // namespace endoddc::data

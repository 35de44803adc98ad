#include "image_codec.h"

#include <filesystem>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "endoddc/data/data_error.h"

namespace endoddc::data {

cv::Mat read_image(const std::string& path, int flags) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw DataError(path, "file not found");
  cv::Mat m;
  try {
    m = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw DataError(path, std::string("cannot be decoded: ") + e.what());
  }
  if (m.empty()) throw DataError(path, "cannot be decoded (truncated, empty or not an image)");
  return m;
}

torch::Tensor read_rgb_png(const std::string& path) {
  const cv::Mat raw = read_image(path, cv::IMREAD_UNCHANGED);
  if (raw.depth() != CV_8U) throw DataError(path, "colour image must be 8-bit");
  cv::Mat rgb;
  switch (raw.channels()) {
    case 1:
      cv::cvtColor(raw, rgb, cv::COLOR_GRAY2RGB);
      break;
    case 3:
      cv::cvtColor(raw, rgb, cv::COLOR_BGR2RGB);
      break;
    case 4:
      cv::cvtColor(raw, rgb, cv::COLOR_BGRA2RGB);
      break;
    default:
      throw DataError(path, "colour image must have 1, 3 or 4 channels, has " + std::to_string(raw.channels()));
  }
  auto hwc = torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8);
  return hwc.permute({2, 0, 1}).to(torch::kFloat32).div_(255.0f).contiguous();
}

void write_image(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  std::string why = "encoder failed";
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    why = e.what();
  }
  if (!ok) throw DataError(path, "cannot write image: " + why);
}

torch::Tensor rgb_to_uint8_hwc(const torch::Tensor& rgb) {
  TORCH_CHECK(rgb.dim() == 3 && rgb.size(0) == 3, "rgb must be [3,H,W]");
  return rgb.to(torch::kCPU, torch::kFloat32).mul(255.0f).round_().clamp_(0, 255).to(torch::kUInt8)
      .permute({1, 2, 0}).contiguous();
}

void write_rgb_png(const std::string& path, const torch::Tensor& rgb) {
  const auto hwc = rgb_to_uint8_hwc(rgb);
  const cv::Mat view(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3, hwc.data_ptr<uint8_t>());
  cv::Mat bgr;
  cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  write_image(path, bgr);
}

}  // namespace endoddc::data

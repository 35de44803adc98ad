// Image file helpers shared by the readers and writers (private to endoddc_core_data).
#pragma once

#include <string>

#include <opencv2/core.hpp>
#include <torch/torch.h>

namespace endoddc::data {

/// cv::imread with errors: DataError(path, "file not found" / "cannot be decoded ...").
cv::Mat read_image(const std::string& path, int flags);
/// An 8-bit RGB (or grey, expanded) image as [3,H,W] float in [0,1]; DataError for other kinds.
torch::Tensor read_rgb_png(const std::string& path);
/// cv::imwrite with errors.
void write_image(const std::string& path, const cv::Mat& image);
/// Writes [3,H,W] float [0,1] RGB as an 8-bit PNG (values rounded).
void write_rgb_png(const std::string& path, const torch::Tensor& rgb);
/// [3,H,W] float [0,1] -> H x W x 3 uint8, RGB order (values rounded and clamped).
torch::Tensor rgb_to_uint8_hwc(const torch::Tensor& rgb);

}  // namespace endoddc::data

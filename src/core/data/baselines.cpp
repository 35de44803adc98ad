#include "endoddc/data/baselines.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "cv_tensor.h"
#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

// IP-Basic's emptiness threshold in the inverted map (0.1 m there; 0.1 mm here).
constexpr float kEmpty = 0.1f;
// ip_basic_options_for keeps the inversion depth this far above the deepest sample.
constexpr double kIpBasicDepthMargin = 1.1;
// The large-fill dilation is repeated at most this often (each pass grows regions by 15 px).
constexpr int kMaxLargeFillPasses = 1000;

torch::Tensor cpu_sparse(const torch::Tensor& sparse, const char* what) {
  TORCH_CHECK(sparse.defined() && sparse.dim() == 3 && sparse.size(0) == 1, what,
              ": sparse depth must be [1,H,W]");
  TORCH_CHECK(sparse.is_floating_point(), what, ": sparse depth must be floating point");
  return sparse.to(torch::kCPU, torch::kFloat32).contiguous();
}

cv::Mat diamond(int size) {
  cv::Mat k = cv::Mat::zeros(size, size, CV_8U);
  const int r = size / 2;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      if (std::abs(x - r) + std::abs(y - r) <= r) k.at<uint8_t>(y, x) = 1;
  return k;
}

cv::Mat full(int size) { return cv::Mat::ones(size, size, CV_8U); }

// Fills the empty pixels of d from a dilation of d with `kernel`; returns whether any were empty.
bool fill_empty(cv::Mat& d, const cv::Mat& kernel) {
  const cv::Mat empty = d < kEmpty;
  if (cv::countNonZero(empty) == 0) return false;
  cv::Mat dilated;
  cv::dilate(d, dilated, kernel);
  dilated.copyTo(d, empty);
  return true;
}

}  // namespace

torch::Tensor nearest_fill(const torch::Tensor& sparse_depth_mm) {
  const auto sparse = cpu_sparse(sparse_depth_mm, "nearest_fill");
  const cv::Mat s = float_plane(sparse, 0);
  const cv::Mat missing = s <= 0.0f;
  auto out = torch::zeros_like(sparse);
  const auto device = sparse_depth_mm.device();
  if (cv::countNonZero(missing) == static_cast<int>(s.total())) return out.to(device);
  cv::Mat dist, labels;
  // Each measured (zero in `missing`) pixel gets its own label; every other pixel the label of
  // the nearest measured one.
  cv::distanceTransform(missing, dist, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  double max_label = 0.0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  std::vector<float> value(static_cast<size_t>(max_label) + 1, 0.0f);
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x)
      if (!missing.at<uint8_t>(y, x)) value[static_cast<size_t>(labels.at<int>(y, x))] = s.at<float>(y, x);
  cv::Mat o = float_plane(out, 0);
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x) o.at<float>(y, x) = value[static_cast<size_t>(labels.at<int>(y, x))];
  return out.to(device);
}

IpBasicOptions ip_basic_options_for(const torch::Tensor& sparse_depth_mm) {
  IpBasicOptions options;
  const double deepest = sparse_depth_mm.numel() > 0 ? sparse_depth_mm.max().item<double>() : 0.0;
  options.max_depth_mm = std::max(options.max_depth_mm, kIpBasicDepthMargin * deepest + 1.0);
  return options;
}

torch::Tensor ip_basic_fill(const torch::Tensor& sparse_depth_mm, const IpBasicOptions& opt) {
  if (!(opt.max_depth_mm > kEmpty) || opt.diamond_kernel < 0 ||
      (opt.diamond_kernel > 0 && opt.diamond_kernel % 2 == 0) || opt.bilateral_sigma_color <= 0.0 ||
      opt.bilateral_sigma_space <= 0.0) {
    throw DataError("IpBasicOptions", "need max_depth_mm > 0.1, an odd or 0 diamond_kernel, positive sigmas");
  }
  const auto sparse = cpu_sparse(sparse_depth_mm, "ip_basic_fill");
  const cv::Mat s = float_plane(sparse, 0);
  const cv::Mat measured = s > 0.0f;
  const int count = cv::countNonZero(measured);
  if (count == 0) return torch::zeros_like(sparse).to(sparse_depth_mm.device());
  double max_in = 0.0;
  cv::minMaxLoc(s, nullptr, &max_in);
  if (max_in >= opt.max_depth_mm - kEmpty) {
    throw DataError("IpBasicOptions", "max_depth_mm (" + std::to_string(opt.max_depth_mm) +
                                          ") must exceed every input depth (max " + std::to_string(max_in) + ")");
  }

  int k = static_cast<int>(opt.diamond_kernel);
  if (k == 0) {
    const double spacing = std::sqrt(static_cast<double>(s.total()) / count);
    k = std::max(5, 2 * static_cast<int>(std::lround(spacing)) + 1);
  }

  // Inversion: near surfaces get large values, so max-filters (dilations) prefer them.
  cv::Mat d = cv::Mat::zeros(s.size(), CV_32F);
  cv::subtract(cv::Scalar(opt.max_depth_mm), s, d, measured);
  cv::dilate(d, d, diamond(k));
  cv::morphologyEx(d, d, cv::MORPH_CLOSE, full(5));
  fill_empty(d, full(7));
  for (int pass = 0; pass < kMaxLargeFillPasses && fill_empty(d, full(31)); ++pass) {
  }
  cv::medianBlur(d, d, 5);
  switch (opt.blur) {
    case IpBasicOptions::Blur::kBilateral: {
      cv::Mat b;
      cv::bilateralFilter(d, b, 5, opt.bilateral_sigma_color, opt.bilateral_sigma_space);
      d = b;
      break;
    }
    case IpBasicOptions::Blur::kGaussian: {
      cv::Mat b;
      cv::GaussianBlur(d, b, cv::Size(5, 5), 0);
      b.copyTo(d, d > kEmpty);
      break;
    }
    case IpBasicOptions::Blur::kNone:
      break;
  }
  auto out = torch::zeros_like(sparse);
  cv::Mat o = float_plane(out, 0);
  cv::subtract(cv::Scalar(opt.max_depth_mm), d, o, d > kEmpty);
  return out.to(sparse_depth_mm.device());
}

}  // namespace endoddc::data

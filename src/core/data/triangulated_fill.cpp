#include "endoddc/data/triangulated_fill.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/delaunay.h"

namespace endoddc::data {
namespace {

// A pixel centre on a triangle's edge belongs to it (both neighbours give it the same value).
constexpr double kEdgeTolerance = 1e-6;

struct Raster {
  int height, width;
  int64_t* corners;  // [3][H*W]
  float* weights;    // [3][H*W]
  uint8_t* covered;
  float* edge;
};

// Every pixel centre inside the triangle with corner pixels (x[k], y[k]) gets its corners and weights.
void rasterize(const std::array<int, 3>& x, const std::array<int, 3>& y, const Raster& r) {
  const double area = static_cast<double>(x[1] - x[0]) * (y[2] - y[0]) - static_cast<double>(x[2] - x[0]) * (y[1] - y[0]);
  if (std::abs(area) < 0.5) return;  // collinear corners: no interior (integer corners: |area| >= 1 otherwise)
  auto squared = [&](int a, int b) { return std::pow(x[a] - x[b], 2) + std::pow(y[a] - y[b], 2); };
  const auto longest = static_cast<float>(std::sqrt(std::max({squared(0, 1), squared(1, 2), squared(2, 0)})));
  const int64_t pixels = static_cast<int64_t>(r.height) * r.width;
  const int x0 = std::max(0, *std::min_element(x.begin(), x.end()));
  const int x1 = std::min(r.width - 1, *std::max_element(x.begin(), x.end()));
  const int y0 = std::max(0, *std::min_element(y.begin(), y.end()));
  const int y1 = std::min(r.height - 1, *std::max_element(y.begin(), y.end()));
  for (int py = y0; py <= y1; ++py) {
    for (int px = x0; px <= x1; ++px) {
      // Barycentric weights from the signed areas opposite each corner.
      const double w0 = (static_cast<double>(x[1] - px) * (y[2] - py) - static_cast<double>(x[2] - px) * (y[1] - py)) / area;
      const double w1 = (static_cast<double>(x[2] - px) * (y[0] - py) - static_cast<double>(x[0] - px) * (y[2] - py)) / area;
      const double w2 = 1.0 - w0 - w1;
      if (w0 < -kEdgeTolerance || w1 < -kEdgeTolerance || w2 < -kEdgeTolerance) continue;
      const int64_t i = static_cast<int64_t>(py) * r.width + px;
      if (r.covered[i] && r.edge[i] == 0.0f) continue;  // a sample stays its own corner
      const std::array<double, 3> w{w0, w1, w2};
      for (int k = 0; k < 3; ++k) {
        r.corners[k * pixels + i] = static_cast<int64_t>(y[k]) * r.width + x[k];
        r.weights[k * pixels + i] = static_cast<float>(w[k]);
      }
      r.covered[i] = 1;
      r.edge[i] = longest;
    }
  }
}

}  // namespace

SampleTriangulation::SampleTriangulation(const torch::Tensor& samples) {
  TORCH_CHECK(samples.dim() == 3 && samples.size(0) == 1, "SampleTriangulation: samples must be [1,H,W], got ",
              samples.sizes());
  samples_ = samples.to(torch::kCPU, torch::kBool).contiguous();
  const int height = static_cast<int>(samples_.size(1)), width = static_cast<int>(samples_.size(2));
  const int64_t pixels = static_cast<int64_t>(height) * width;
  // Every pixel starts as its own corner with weight 0 (not covered); a sample with weight 1.
  corners_ = torch::arange(pixels, torch::kLong).repeat({3, 1}).contiguous();
  weights_ = torch::zeros({3, pixels}, torch::kFloat);
  weights_[0].copy_(samples_.view({pixels}).to(torch::kFloat));
  auto covered = samples_.to(torch::kUInt8).clone();
  edge_px_ = torch::zeros({1, height, width}, torch::kFloat);
  const bool* is_sample = samples_.data_ptr<bool>();

  std::vector<PixelPoint> points;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (is_sample[static_cast<int64_t>(y) * width + x]) points.push_back({x, y});
    }
  }
  const Raster raster{height, width, corners_.data_ptr<int64_t>(), weights_.data_ptr<float>(), covered.data_ptr<uint8_t>(),
                      edge_px_.data_ptr<float>()};
  for (const auto& triangle : delaunay_triangles(points)) {
    std::array<int, 3> x{}, y{};
    for (int k = 0; k < 3; ++k) x[k] = points[triangle[k]].x, y[k] = points[triangle[k]].y;
    rasterize(x, y, raster);
  }
  covered_ = covered.to(torch::kBool);
  locate_nearest_samples();
}

void SampleTriangulation::locate_nearest_samples() {
  const int height = static_cast<int>(samples_.size(1)), width = static_cast<int>(samples_.size(2));
  const int64_t pixels = static_cast<int64_t>(height) * width;
  nearest_ = torch::arange(pixels, torch::kLong);
  resolution_px_ = torch::full({1, height, width}, std::numeric_limits<float>::infinity());
  has_samples_ = samples_.any().item<bool>();
  if (!has_samples_) return;
  // The same distance transform as nearest_fill: each sample its own label, every other pixel
  // the label of the nearest sample.
  auto missing_pixels = samples_.logical_not().to(torch::kUInt8).contiguous();
  const cv::Mat missing(height, width, CV_8U, missing_pixels.data_ptr<uint8_t>());
  cv::Mat distance, labels;
  cv::distanceTransform(missing, distance, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  double max_label = 0.0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  std::vector<int64_t> sample_of_label(static_cast<size_t>(max_label) + 1, 0);
  const bool* is_sample = samples_.data_ptr<bool>();
  for (int64_t i = 0; i < pixels; ++i) {
    if (is_sample[i]) sample_of_label[static_cast<size_t>(labels.ptr<int>()[i])] = i;
  }
  int64_t* nearest = nearest_.data_ptr<int64_t>();
  float* resolution = resolution_px_.data_ptr<float>();
  const float* edge = edge_px_.data_ptr<float>();
  const bool* covered = covered_.data_ptr<bool>();
  for (int64_t i = 0; i < pixels; ++i) {
    nearest[i] = sample_of_label[static_cast<size_t>(labels.ptr<int>()[i])];
    resolution[i] = covered[i] ? edge[i] : 2.0f * distance.ptr<float>()[i];
  }
}

TriangulatedFill SampleTriangulation::interpolate(const torch::Tensor& values) const {
  TORCH_CHECK(values.sizes() == samples_.sizes(), "SampleTriangulation: values must be ", samples_.sizes(), ", got ",
              values.sizes());
  const auto v = values.to(torch::kCPU, torch::kFloat).reshape({-1});
  const auto blended = (v.index({corners_}) * weights_).sum(0).view(samples_.sizes());  // [1,H,W]
  const auto value = torch::where(covered_, blended, torch::zeros_like(blended));
  const auto nearest = has_samples_ ? v.index({nearest_}).view(samples_.sizes()) : torch::zeros_like(blended);
  return {value, covered_, edge_px_, torch::where(covered_, blended, nearest), resolution_px_};
}

TriangulatedFill triangulated_fill(const torch::Tensor& values, const torch::Tensor& samples) {
  auto fill = SampleTriangulation(samples).interpolate(values);
  const auto device = values.device();
  return {fill.value.to(device), fill.covered.to(device), fill.edge_px.to(device), fill.extended.to(device),
          fill.resolution_px.to(device)};
}

torch::Tensor linear_fill(const torch::Tensor& sparse_depth_mm) {
  TORCH_CHECK(sparse_depth_mm.dim() == 3 && sparse_depth_mm.size(0) == 1, "linear_fill: sparse depth must be [1,H,W]");
  const auto sparse = sparse_depth_mm.to(torch::kCPU, torch::kFloat);
  return triangulated_fill(sparse, sparse > kValidDepthThresholdMm).extended.to(sparse_depth_mm.device());
}

}  // namespace endoddc::data

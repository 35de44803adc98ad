#include "endoddc/data/triangulated_fill.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"

namespace endoddc::data {
namespace {

// Subdiv2D locates each new point by walking from the last one, so inserting them in a
// boustrophedon over bands of rows keeps every walk short.
constexpr int kBandRows = 8;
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

  std::vector<cv::Point2f> points;
  for (int band = 0; band * kBandRows < height; ++band) {
    const int y_end = std::min(height, (band + 1) * kBandRows);
    for (int step = 0; step < width; ++step) {
      const int x = band % 2 == 0 ? step : width - 1 - step;
      for (int y = band * kBandRows; y < y_end; ++y) {
        if (is_sample[static_cast<int64_t>(y) * width + x]) points.emplace_back(static_cast<float>(x), static_cast<float>(y));
      }
    }
  }
  if (points.size() >= 3) {
    cv::Subdiv2D subdivision(cv::Rect(0, 0, width, height));
    subdivision.insert(points);
    std::vector<cv::Vec6f> triangles;
    subdivision.getTriangleList(triangles);
    const Raster raster{height, width, corners_.data_ptr<int64_t>(), weights_.data_ptr<float>(), covered.data_ptr<uint8_t>(),
                        edge_px_.data_ptr<float>()};
    for (const auto& t : triangles) {
      std::array<int, 3> x{}, y{};
      bool inside = true;
      for (int k = 0; k < 3 && inside; ++k) {
        x[k] = static_cast<int>(std::lround(t[2 * k]));
        y[k] = static_cast<int>(std::lround(t[2 * k + 1]));
        // Subdiv2D's bounding triangle has corners far outside the frame: skip its triangles.
        inside = x[k] >= 0 && x[k] < width && y[k] >= 0 && y[k] < height && is_sample[static_cast<int64_t>(y[k]) * width + x[k]];
      }
      if (inside) rasterize(x, y, raster);
    }
  }
  covered_ = covered.to(torch::kBool);
}

TriangulatedFill SampleTriangulation::interpolate(const torch::Tensor& values) const {
  TORCH_CHECK(values.sizes() == samples_.sizes(), "SampleTriangulation: values must be ", samples_.sizes(), ", got ",
              values.sizes());
  const auto v = values.to(torch::kCPU, torch::kFloat).reshape({-1});
  const auto blended = (v.index({corners_}) * weights_).sum(0).view(samples_.sizes());  // [1,H,W]
  return {torch::where(covered_, blended, torch::zeros_like(blended)), covered_, edge_px_};
}

TriangulatedFill triangulated_fill(const torch::Tensor& values, const torch::Tensor& samples) {
  auto fill = SampleTriangulation(samples).interpolate(values);
  const auto device = values.device();
  return {fill.value.to(device), fill.covered.to(device), fill.edge_px.to(device)};
}

torch::Tensor linear_fill(const torch::Tensor& sparse_depth_mm) {
  TORCH_CHECK(sparse_depth_mm.dim() == 3 && sparse_depth_mm.size(0) == 1, "linear_fill: sparse depth must be [1,H,W]");
  const auto sparse = sparse_depth_mm.to(torch::kCPU, torch::kFloat);
  const auto nearest = nearest_fill(sparse);
  const auto linear = triangulated_fill(sparse, sparse > kValidDepthThresholdMm);
  return torch::where(linear.covered, linear.value, nearest).to(sparse_depth_mm.device());
}

}  // namespace endoddc::data

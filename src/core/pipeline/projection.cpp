#include "endoddc/pipeline/projection.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "endoddc/pipeline/input_error.h"

namespace endoddc::pipeline {

namespace {

void check_focal_length(const data::Intrinsics& K, const char* caller) {
  if (!(std::isfinite(K.fx) && std::isfinite(K.fy) && K.fx != 0.0 && K.fy != 0.0)) {
    std::ostringstream message;
    message << caller << ": the focal lengths must be finite and non-zero, got fx " << K.fx
            << ", fy " << K.fy;
    throw InputError(message.str());
  }
}

// The pixels back_project keeps: `valid`, or positive finite depth when it is undefined.
torch::Tensor back_projection_mask(const torch::Tensor& depth, const data::Intrinsics& K,
                                   const torch::Tensor& valid, const char* caller) {
  check_focal_length(K, caller);
  std::ostringstream problem;
  if (!depth.defined() || depth.dim() != 2 || !depth.is_floating_point()) {
    problem << caller << ": depth must be a float [H,W] tensor, got ";
    if (depth.defined()) {
      problem << depth.scalar_type() << " " << depth.sizes();
    } else {
      problem << "an undefined tensor";
    }
    throw InputError(problem.str());
  }
  if (!valid.defined()) return torch::isfinite(depth) & (depth > 0);
  if (valid.sizes() != depth.sizes() || valid.scalar_type() != torch::kBool) {
    problem << caller << ": valid must be a bool tensor of the depth's shape " << depth.sizes()
            << ", got " << valid.scalar_type() << " " << valid.sizes();
    throw InputError(problem.str());
  }
  return valid.to(depth.device());
}

}  // namespace

torch::Tensor project_points(const torch::Tensor& points, const data::Intrinsics& K, int64_t height,
                             int64_t width) {
  check_focal_length(K, "project_points");
  if (height <= 0 || width <= 0) {
    throw InputError("project_points: the image size must be positive, got " +
                     std::to_string(height) + " x " + std::to_string(width) + " (height x width)");
  }
  if (!points.defined() || points.dim() != 2 || points.size(1) != 3 ||
      !points.is_floating_point()) {
    std::ostringstream message;
    message << "project_points: points must be a float [N,3] tensor, got ";
    if (points.defined()) {
      message << points.scalar_type() << " " << points.sizes();
    } else {
      message << "an undefined tensor";
    }
    throw InputError(message.str());
  }

  // Pixel coordinates in float64 so that rounding to the nearest centre is not decided by float32
  // error at kilopixel coordinates.
  const auto xyz = points.to(torch::kDouble);  // [N,3]
  const auto x = xyz.select(1, 0);
  const auto y = xyz.select(1, 1);
  const auto z = xyz.select(1, 2);
  const auto u = torch::floor(x / z * K.fx + K.cx + 0.5);  // [N], nearest column
  const auto v = torch::floor(y / z * K.fy + K.cy + 0.5);  // [N], nearest row
  // Non-finite coordinates fail every comparison, so this also drops NaN and infinite points
  // before any conversion to an integer index.
  const auto keep = torch::isfinite(xyz).all(1) & (z > 0) & (u >= 0) &
                    (u < static_cast<double>(width)) & (v >= 0) & (v < static_cast<double>(height));
  const auto flat_index =
      (v.masked_select(keep) * static_cast<double>(width) + u.masked_select(keep)).to(torch::kLong);
  const auto z_kept = points.select(1, 2).masked_select(keep).to(torch::kFloat);  // [M]
  // amin does not depend on the order of colliding writes, so the visible surface wins
  // deterministically.
  const auto depth =
      torch::zeros({height * width}, torch::dtype(torch::kFloat).device(points.device()))
          .scatter_reduce(0, flat_index, z_kept, "amin", /*include_self=*/false);
  return depth.view({height, width});
}

torch::Tensor back_project(const torch::Tensor& depth, const data::Intrinsics& K,
                           const torch::Tensor& valid) {
  const auto mask = back_projection_mask(depth, K, valid, "back_project");  // [H,W] bool
  const auto options = torch::dtype(torch::kDouble).device(depth.device());
  // Per-column and per-row ray slopes, so each coordinate costs one multiplication by z.
  const auto x_per_z = ((torch::arange(depth.size(1), options) - K.cx) / K.fx)
                           .to(torch::kFloat)
                           .unsqueeze(0);  // [1,W]
  const auto y_per_z = ((torch::arange(depth.size(0), options) - K.cy) / K.fy)
                           .to(torch::kFloat)
                           .unsqueeze(1);                              // [H,1]
  const auto z = depth.to(torch::kFloat);                              // [H,W]
  const auto cloud = torch::stack({z * x_per_z, z * y_per_z, z}, -1);  // [H,W,3]
  return cloud.masked_fill(mask.logical_not().unsqueeze(-1),
                           std::numeric_limits<float>::quiet_NaN());
}

torch::Tensor back_project_valid(const torch::Tensor& depth, const data::Intrinsics& K,
                                 const torch::Tensor& valid) {
  const auto mask = back_projection_mask(depth, K, valid, "back_project_valid");  // [H,W] bool
  return back_project(depth, K, mask).view({-1, 3}).index({mask.reshape({-1})});  // [N,3]
}

}  // namespace endoddc::pipeline

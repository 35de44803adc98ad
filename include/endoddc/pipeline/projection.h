// Points <-> depth images through a pinhole camera (ROS-free; the nodelet's clouds and the sparse
// point input both come through here). Units in = units out (the pipeline uses mm).
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"

namespace endoddc::pipeline {

/// Projects points [N,3] float (x right, y down, z forward, in the camera's optical frame) to a
/// depth image [H,W] float32 of z: each point goes to the pixel whose centre is nearest to
/// (fx x/z + cx, fy y/z + cy); where several points share a pixel the smallest z wins (the visible
/// surface). Points with z <= 0, non-finite coordinates or outside the image are ignored; pixels
/// without a point are 0. Throws InputError for a bad shape or K with a zero focal length.
torch::Tensor project_points(const torch::Tensor& points, const data::Intrinsics& K, int64_t height, int64_t width);

/// Back-projects a depth image [H,W] (z, float) to an organised cloud [H,W,3] float32 with
/// x = (u - cx) z / fx, y = (v - cy) z / fy; pixels where `valid` ([H,W] bool; undefined = depth > 0
/// and finite) is false get NaN in all three coordinates. Throws InputError for depth that is not a
/// floating-point [H,W] tensor, a `valid` that is not bool [H,W], or K with a zero focal length.
torch::Tensor back_project(const torch::Tensor& depth, const data::Intrinsics& K, const torch::Tensor& valid = {});

/// The valid points of back_project as [N,3] (row-major pixel order).
torch::Tensor back_project_valid(const torch::Tensor& depth, const data::Intrinsics& K, const torch::Tensor& valid = {});

}  // namespace endoddc::pipeline

// What every dataset does to a raw frame: an optional transform, then sparse-depth simulation
// (NETWORK.md §11.6: sparse samples are drawn after augmentation, from the augmented GT).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "endoddc/data/depth_sample.h"
#include "endoddc/data/sensor_range.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/data/transforms.h"

namespace endoddc::data {

struct SampleProcessing {
  /// Applied first; null = the frame as read.
  std::shared_ptr<const FrameTransform> transform;
  /// Sensor model; unset = sparse_depth_mm all zero.
  std::optional<SparseSamplerOptions> sparse = SparseSamplerOptions{};
  /// Set: every sample draws its own sensor from this range (draw_sensor, at the sample's size),
  /// replacing `sparse`'s pattern, count and noise; `sparse` must be set and keeps its mask-out.
  std::optional<SensorRange> sensor_range;
  /// Probability that a sample's RGB is replaced by its per-channel mean after the sparse depth
  /// is drawn (the stereo pattern reads the texture first): a sample the network must complete from
  /// the depth alone, so it cannot lean on shading and texture it may never see again. In [0, 1].
  double rgb_dropout = 0.0;
  /// Probability that a sample's RGB is relit (data/relighting.h: exposure, gamma, channel gains, a
  /// smooth gain field) after its sparse depth is drawn and before the dropout: photometry beyond
  /// the renderer's ranges, on the same geometry and samples. In [0, 1].
  double relight = 0.0;
  /// Probability that a sample's surface is reshaped (data/depth_warp.h: a smooth gain on the
  /// ground-truth depth) after the transform and before the sparse depth is drawn from it, so the
  /// samples lie on the new surface while the image shows the old one. In [0, 1].
  double depth_warp = 0.0;
  /// Seed of all the randomness (the reference seeds 43 for testing).
  uint64_t seed = 43;

  /// The processed sample. Its randomness is a function of (seed, epoch, index) only, so the
  /// result does not depend on the order or the thread in which samples are read.
  DepthSample apply(DepthSample raw, uint64_t index, uint64_t epoch) const;
};

}  // namespace endoddc::data

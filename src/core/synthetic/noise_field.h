// Tabulated 2-D value noise, periodic in y (private to endoddc_core_synthetic).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "endoddc/data/random.h"

namespace endoddc::synthetic {
using data::hash64;

/// Value noise in [-1, 1] on a lattice of x_cells columns (x clamped to [0, x_cells - 1]) and
/// `period` rows that wrap round: eval(x, y) takes x in lattice cells and y in turns (period 1),
/// so a field over (arc length, angle) has no seam. C1 (smoothstep) interpolation.
class NoiseField {
 public:
  NoiseField() = default;
  NoiseField(int x_cells, int period, uint64_t seed)
      : x_cells_(std::max(2, x_cells)), period_(std::max(1, period)),
        values_(static_cast<size_t>(x_cells_) * period_) {
    for (size_t i = 0; i < values_.size(); ++i) {
      values_[i] = static_cast<float>(2.0 * (static_cast<double>(hash64(seed ^ hash64(i)) >> 11) * 0x1.0p-53) - 1.0);
    }
  }

  int period() const { return period_; }

  double eval(double x, double y_turns) const {
    double dx, dy;
    return eval_grad(x, y_turns, dx, dy);
  }

  /// Value and its derivatives along x (per cell) and y (per turn).
  double eval_grad(double x, double y_turns, double& d_dx, double& d_dy) const {
    x = std::clamp(x, 0.0, static_cast<double>(x_cells_ - 1) - 1e-9);
    const double y = y_turns * period_;
    const double fx = std::floor(x), fy = std::floor(y);
    const int ix = static_cast<int>(fx);
    int iy = static_cast<int>(static_cast<int64_t>(fy) % period_);
    if (iy < 0) iy += period_;
    const int iy1 = iy + 1 == period_ ? 0 : iy + 1;
    const double rx = x - fx, ry = y - fy;
    const double tx = rx * rx * (3.0 - 2.0 * rx), ty = ry * ry * (3.0 - 2.0 * ry);
    const double dtx = 6.0 * rx * (1.0 - rx), dty = 6.0 * ry * (1.0 - ry);
    const float* c0 = &values_[static_cast<size_t>(ix) * period_];
    const float* c1 = c0 + period_;
    const double a = c0[iy] + tx * (c1[iy] - c0[iy]);
    const double b = c0[iy1] + tx * (c1[iy1] - c0[iy1]);
    d_dx = dtx * ((c1[iy] - c0[iy]) + ty * ((c1[iy1] - c0[iy1]) - (c1[iy] - c0[iy])));
    d_dy = dty * (b - a) * period_;
    return a + ty * (b - a);
  }

 private:
  int x_cells_ = 2;
  int period_ = 1;
  std::vector<float> values_;
};

}  // namespace endoddc::synthetic

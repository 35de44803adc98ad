// Delaunay triangulation of distinct integer pixel positions, by a radial sweep.
//
// The points are taken in order of their distance from a seed triangle's circumcentre, each joined
// to the hull edges it sees and the new edges flipped until every triangle's circumcircle is empty
// (a sweep-hull). With integer coordinates every predicate is evaluated exactly, so no point is lost
// to round-off and cocircular points (the lattices of ToF grids and spots) need no tie-breaking:
// an edge is flipped only when the opposite corner is strictly inside the circumcircle.
//
// The pipeline triangulates every frame's samples at the camera's resolution (tens of thousands of
// points for a stereo sensor), so the sweep is O(n log n) with a hashed hull lookup; OpenCV's
// Subdiv2D, which walks from the last point to each new one, took ~90 ms for 50000 points here.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace endoddc::data {

struct PixelPoint {
  int32_t x, y;
};

/// points: distinct pixel positions, 0 <= x, y < 32768 (std::invalid_argument otherwise) ->
/// triangles as index triples into points, all of one orientation, covering the points' convex hull
/// exactly once. Empty for fewer than three points or when all are on one line.
std::vector<std::array<int32_t, 3>> delaunay_triangles(const std::vector<PixelPoint>& points);

}  // namespace endoddc::data

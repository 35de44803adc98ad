// The sweep's triangulation is Delaunay and tiles the convex hull: checked by brute force on
// scattered points and on the degenerate lattices sensors produce (ToF grids, every pixel a sample),
// where most quadruples of points are cocircular and many are collinear.
#include "endoddc/data/delaunay.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <utility>

namespace endoddc::data {
namespace {

int64_t cross(const PixelPoint& a, const PixelPoint& b, const PixelPoint& c) {
  return static_cast<int64_t>(b.x - a.x) * (c.y - a.y) - static_cast<int64_t>(b.y - a.y) * (c.x - a.x);
}

// p strictly inside the circle through a, b, c (not on one line), from its centre: with
// centre = a + u / d, |p - centre|^2 < |a - centre|^2 is |(p - a) d - u|^2 < |u|^2, in integers.
bool inside_circle(const PixelPoint& a, const PixelPoint& b, const PixelPoint& c, const PixelPoint& p) {
  using Wide = __int128;
  const Wide bx = b.x - a.x, by = b.y - a.y, cx = c.x - a.x, cy = c.y - a.y;
  const Wide d = 2 * (bx * cy - by * cx);
  const Wide ux = cy * (bx * bx + by * by) - by * (cx * cx + cy * cy);
  const Wide uy = bx * (cx * cx + cy * cy) - cx * (bx * bx + by * by);
  const Wide rx = (p.x - a.x) * d - ux, ry = (p.y - a.y) * d - uy;
  return rx * rx + ry * ry < ux * ux + uy * uy;
}

// Twice the area of the points' convex hull (monotone chain).
int64_t doubled_hull_area(std::vector<PixelPoint> p) {
  std::sort(p.begin(), p.end(), [](auto& l, auto& r) { return std::make_pair(l.x, l.y) < std::make_pair(r.x, r.y); });
  std::vector<PixelPoint> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  int64_t area = 0;
  for (size_t i = 0; i + 1 < k; ++i) area += static_cast<int64_t>(hull[i].x) * hull[i + 1].y - static_cast<int64_t>(hull[i + 1].x) * hull[i].y;
  return std::abs(area);
}

void expect_delaunay_tiling(const std::vector<PixelPoint>& points) {
  const auto triangles = delaunay_triangles(points);
  ASSERT_FALSE(triangles.empty());
  int64_t doubled_area = 0;
  std::set<std::pair<int32_t, int32_t>> directed_edges;
  std::vector<bool> used(points.size(), false);
  for (const auto& t : triangles) {
    const int64_t c = cross(points[t[0]], points[t[1]], points[t[2]]);
    ASSERT_LT(c, 0) << "degenerate or flipped triangle";
    doubled_area -= c;
    for (int k = 0; k < 3; ++k) {
      used[t[k]] = true;
      // Each directed edge once: no two triangles overlap along an edge.
      EXPECT_TRUE(directed_edges.insert({t[k], t[(k + 1) % 3]}).second);
    }
    for (const auto& p : points) {
      ASSERT_FALSE(inside_circle(points[t[0]], points[t[1]], points[t[2]], p)) << "a point inside a triangle's circumcircle";
    }
  }
  // Consistently oriented, edge-manifold triangles whose areas add up to the hull's tile it.
  EXPECT_EQ(doubled_area, doubled_hull_area(points));
  EXPECT_EQ(std::count(used.begin(), used.end(), false), 0) << "points left out of the triangulation";
}

TEST(Delaunay, ScatteredPixelsGiveADelaunayTilingOfTheirHull) {
  std::mt19937 rng(3);
  std::set<std::pair<int, int>> taken;
  std::vector<PixelPoint> points;
  while (points.size() < 600) {
    const int x = std::uniform_int_distribution<int>(0, 319)(rng), y = std::uniform_int_distribution<int>(0, 255)(rng);
    if (taken.insert({x, y}).second) points.push_back({x, y});
  }
  expect_delaunay_tiling(points);
}

TEST(Delaunay, CocircularAndCollinearLatticesAreTiledToo) {
  std::vector<PixelPoint> grid, every_pixel, two_lines;
  for (int y = 10; y < 250; y += 16) {
    for (int x = 12; x < 310; x += 20) grid.push_back({x, y});
  }
  for (int y = 0; y < 24; ++y) {
    for (int x = 0; x < 30; ++x) every_pixel.push_back({x, y});
  }
  for (int x = 0; x < 100; x += 3) two_lines.push_back({x, 5}), two_lines.push_back({x + 1, 40});
  expect_delaunay_tiling(grid);
  expect_delaunay_tiling(every_pixel);
  expect_delaunay_tiling(two_lines);
}

TEST(Delaunay, TooFewOrCollinearPointsHaveNoTrianglesAndOutOfRangeOnesAreRefused) {
  EXPECT_TRUE(delaunay_triangles({}).empty());
  EXPECT_TRUE(delaunay_triangles({{1, 1}, {5, 9}}).empty());
  EXPECT_TRUE(delaunay_triangles({{0, 0}, {2, 1}, {4, 2}, {8, 4}}).empty());
  EXPECT_EQ(delaunay_triangles({{0, 0}, {2, 1}, {4, 2}, {8, 4}, {3, 0}}).size(), 3u);
  EXPECT_THROW(delaunay_triangles({{0, 0}, {1, 0}, {-1, 3}}), std::invalid_argument);
  EXPECT_THROW(delaunay_triangles({{-1, 0}}), std::invalid_argument);
  EXPECT_THROW(delaunay_triangles({{0, 0}, {1, 0}, {0, 40000}}), std::invalid_argument);
}

}  // namespace
}  // namespace endoddc::data

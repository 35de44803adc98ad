#include "endoddc/data/delaunay.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace endoddc::data {
namespace {

constexpr int32_t kCoordinateLimit = 1 << 15;  // keeps every exact predicate inside 128 bits
constexpr int32_t kNone = -1;

using Wide = __int128;

// Twice the signed area of (a, b, c): > 0 counter-clockwise in x-right, y-up axes.
int64_t cross(const PixelPoint& a, const PixelPoint& b, const PixelPoint& c) {
  return static_cast<int64_t>(b.x - a.x) * (c.y - a.y) - static_cast<int64_t>(b.y - a.y) * (c.x - a.x);
}

// p strictly inside the circumcircle of (a, b, c), a triangle with cross(a, b, c) < 0 (the
// orientation every triangle here has).
bool inside_circumcircle(const PixelPoint& a, const PixelPoint& b, const PixelPoint& c, const PixelPoint& p) {
  const int64_t dx = a.x - p.x, dy = a.y - p.y, ex = b.x - p.x, ey = b.y - p.y, fx = c.x - p.x, fy = c.y - p.y;
  const Wide ap = dx * dx + dy * dy, bp = ex * ex + ey * ey, cp = fx * fx + fy * fy;
  const Wide det = dx * (ey * cp - bp * fy) - dy * (ex * cp - bp * fx) + ap * (ex * fy - ey * fx);
  return det < 0;
}

// Radius of (a, b, c)'s circumcircle, squared; infinite when they are on one line. Only to choose
// the seed triangle, so long double is enough.
long double circumradius_squared(const PixelPoint& a, const PixelPoint& b, const PixelPoint& c) {
  const long double bx = b.x - a.x, by = b.y - a.y, cx = c.x - a.x, cy = c.y - a.y;
  const long double d = 2 * (bx * cy - by * cx);
  if (d == 0) return std::numeric_limits<long double>::infinity();
  const long double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  const long double ux = (cy * b2 - by * c2) / d, uy = (bx * c2 - cx * b2) / d;
  return ux * ux + uy * uy;
}

int64_t squared_distance(const PixelPoint& a, const PixelPoint& b) {
  const int64_t dx = a.x - b.x, dy = a.y - b.y;
  return dx * dx + dy * dy;
}

class Sweep {
 public:
  explicit Sweep(const std::vector<PixelPoint>& points) : points_(points) {}

  std::vector<std::array<int32_t, 3>> run() {
    for (const auto& p : points_) {
      if (p.x < 0 || p.y < 0 || p.x >= kCoordinateLimit || p.y >= kCoordinateLimit) {
        throw std::invalid_argument("delaunay_triangles: pixel (" + std::to_string(p.x) + ", " + std::to_string(p.y) +
                                    ") is outside [0, 32768)");
      }
    }
    if (points_.size() < 3 || !choose_seed()) return {};
    sort_by_distance_from_seed_circumcentre();
    start_hull();
    for (int32_t i : order_) {
      if (i != seed_[0] && i != seed_[1] && i != seed_[2]) add_point(i);
    }
    std::vector<std::array<int32_t, 3>> triangles(corners_.size() / 3);
    for (size_t t = 0; t < triangles.size(); ++t) triangles[t] = {corners_[3 * t], corners_[3 * t + 1], corners_[3 * t + 2]};
    return triangles;
  }

 private:
  // The point nearest the bounding box's centre, its nearest neighbour, and the third point that
  // makes the smallest circumcircle with them: no other point is inside that circle (any point in
  // it would be nearer the first than its nearest neighbour is, or make a smaller circle).
  bool choose_seed() {
    int64_t min_x = kCoordinateLimit, min_y = kCoordinateLimit, max_x = -1, max_y = -1;
    for (const auto& p : points_) {
      min_x = std::min<int64_t>(min_x, p.x), max_x = std::max<int64_t>(max_x, p.x);
      min_y = std::min<int64_t>(min_y, p.y), max_y = std::max<int64_t>(max_y, p.y);
    }
    const auto n = static_cast<int32_t>(points_.size());
    // Doubled coordinates keep the centre integral.
    const PixelPoint centre2{static_cast<int32_t>(min_x + max_x), static_cast<int32_t>(min_y + max_y)};
    auto nearest_to = [&](auto distance, int32_t skip_a, int32_t skip_b) {
      int32_t best = kNone;
      for (int32_t i = 0; i < n; ++i) {
        if (i == skip_a || i == skip_b) continue;
        if (best == kNone || distance(i) < distance(best)) best = i;
      }
      return best;
    };
    const int32_t i0 = nearest_to(
        [&](int32_t i) { return squared_distance({2 * points_[i].x, 2 * points_[i].y}, centre2); }, kNone, kNone);
    const int32_t i1 = nearest_to([&](int32_t i) { return squared_distance(points_[i], points_[i0]); }, i0, kNone);
    const int32_t i2 = nearest_to(
        [&](int32_t i) { return circumradius_squared(points_[i0], points_[i1], points_[i]); }, i0, i1);
    if (cross(points_[i0], points_[i1], points_[i2]) == 0) return false;  // every point on one line
    seed_ = {i0, i1, i2};
    if (cross(points_[i0], points_[i1], points_[i2]) > 0) std::swap(seed_[1], seed_[2]);
    return true;
  }

  // Each point's squared distance from the seed's circumcentre, exactly: with the centre at
  // seed0 + (ux, uy) / d, the key is |(p - seed0) d - (ux, uy)|^2. In that order every point lies
  // outside the hull of those before it, so it always sees a hull edge.
  void sort_by_distance_from_seed_circumcentre() {
    const auto& a = points_[seed_[0]];
    const Wide bx = points_[seed_[1]].x - a.x, by = points_[seed_[1]].y - a.y;
    const Wide cx = points_[seed_[2]].x - a.x, cy = points_[seed_[2]].y - a.y;
    const Wide d = 2 * (bx * cy - by * cx);
    const Wide b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
    const Wide ux = cy * b2 - by * c2, uy = bx * c2 - cx * b2;
    const auto n = points_.size();
    std::vector<std::pair<Wide, int32_t>> keyed(n);
    for (size_t i = 0; i < n; ++i) {
      const Wide rx = (points_[i].x - a.x) * d - ux, ry = (points_[i].y - a.y) * d - uy;
      keyed[i] = {rx * rx + ry * ry, static_cast<int32_t>(i)};
    }
    std::sort(keyed.begin(), keyed.end());  // ties (cocircular points) in index order
    order_.resize(n);
    for (size_t i = 0; i < n; ++i) order_[i] = keyed[i].second;
    centre_x_ = static_cast<double>(a.x) + static_cast<double>(ux) / static_cast<double>(d);
    centre_y_ = static_cast<double>(a.y) + static_cast<double>(uy) / static_cast<double>(d);
  }

  void start_hull() {
    const auto n = points_.size();
    hull_next_.assign(n, kNone);
    hull_prev_.assign(n, kNone);
    hull_triangle_.assign(n, kNone);
    hash_.assign(static_cast<size_t>(std::ceil(std::sqrt(static_cast<double>(n)))), kNone);
    corners_.reserve(6 * n);
    opposite_.reserve(6 * n);
    const auto [i0, i1, i2] = seed_;
    hull_next_[i0] = hull_prev_[i2] = i1;
    hull_next_[i1] = hull_prev_[i0] = i2;
    hull_next_[i2] = hull_prev_[i1] = i0;
    hull_triangle_[i0] = 0, hull_triangle_[i1] = 1, hull_triangle_[i2] = 2;
    for (int32_t i : seed_) hash_[hash_key(i)] = i;
    add_triangle(i0, i1, i2, kNone, kNone, kNone);
  }

  // The hull edge a -> b faces p: p is strictly on its outer side.
  bool sees(int32_t p, int32_t a, int32_t b) const { return cross(points_[p], points_[a], points_[b]) > 0; }

  void add_point(int32_t i) {
    // A hull vertex near i's direction from the centre, then forward to the first edge i sees.
    int32_t start = kNone;
    const size_t key = hash_key(i);
    for (size_t j = 0; j < hash_.size(); ++j) {
      start = hash_[(key + j) % hash_.size()];
      if (start != kNone && start != hull_next_[start]) break;  // a removed vertex points at itself
    }
    start = hull_prev_[start];
    int32_t e = start;
    while (!sees(i, e, hull_next_[e])) {
      e = hull_next_[e];
      if (e == start) return;  // cannot happen in distance order; a point seeing nothing is dropped
    }
    // The first new triangle, then the visible edges after it and, if e was where the walk began,
    // the visible ones before it.
    int32_t t = add_triangle(e, i, hull_next_[e], kNone, kNone, hull_triangle_[e]);
    hull_triangle_[i] = legalize(t + 2);
    hull_triangle_[e] = t;
    int32_t next = hull_next_[e];
    for (int32_t q = hull_next_[next]; sees(i, next, q); q = hull_next_[next]) {
      t = add_triangle(next, i, q, hull_triangle_[i], kNone, hull_triangle_[next]);
      hull_triangle_[i] = legalize(t + 2);
      hull_next_[next] = next;
      next = q;
    }
    if (e == start) {
      for (int32_t q = hull_prev_[e]; sees(i, q, e); q = hull_prev_[e]) {
        t = add_triangle(q, i, e, kNone, hull_triangle_[e], hull_triangle_[q]);
        legalize(t + 2);
        hull_triangle_[q] = t;
        hull_next_[e] = e;
        e = q;
      }
    }
    hull_prev_[i] = e;
    hull_next_[e] = hull_prev_[next] = i;
    hull_next_[i] = next;
    hash_[hash_key(i)] = i;
    hash_[hash_key(e)] = e;
  }

  // Flips the edge of half-edge a, and those it uncovers, until the triangles on both sides of each
  // are Delaunay; returns the half-edge that ends up where a's triangle's third edge was.
  int32_t legalize(int32_t a) {
    int32_t ar = 0;
    while (true) {
      const int32_t b = opposite_[a];
      const int32_t a0 = a - a % 3;
      ar = a0 + (a + 2) % 3;
      if (b == kNone) {
        if (flip_stack_.empty()) break;
        a = flip_stack_.back(), flip_stack_.pop_back();
        continue;
      }
      const int32_t b0 = b - b % 3;
      const int32_t al = a0 + (a + 1) % 3;
      const int32_t bl = b0 + (b + 2) % 3;
      const int32_t p0 = corners_[ar], pr = corners_[a], pl = corners_[al], p1 = corners_[bl];
      if (inside_circumcircle(points_[p0], points_[pr], points_[pl], points_[p1])) {
        corners_[a] = p1;
        corners_[b] = p0;
        const int32_t hbl = opposite_[bl];
        // bl was on the hull: the hull vertex it starts from (every hull half-edge starts at the
        // vertex that keeps it) now keeps a.
        if (hbl == kNone && hull_triangle_[corners_[bl]] == bl) hull_triangle_[corners_[bl]] = a;
        link(a, hbl);
        link(b, opposite_[ar]);
        link(ar, bl);
        flip_stack_.push_back(b0 + (b + 1) % 3);
      } else {
        if (flip_stack_.empty()) break;
        a = flip_stack_.back(), flip_stack_.pop_back();
      }
    }
    return ar;
  }

  int32_t add_triangle(int32_t i0, int32_t i1, int32_t i2, int32_t a, int32_t b, int32_t c) {
    const auto t = static_cast<int32_t>(corners_.size());
    corners_.insert(corners_.end(), {i0, i1, i2});
    opposite_.insert(opposite_.end(), {kNone, kNone, kNone});
    link(t, a);
    link(t + 1, b);
    link(t + 2, c);
    return t;
  }

  void link(int32_t a, int32_t b) {
    opposite_[a] = b;
    if (b != kNone) opposite_[b] = a;
  }

  // Buckets hull vertices by their angle around the seed's circumcentre (a monotone stand-in for
  // atan2 that needs no trigonometry).
  size_t hash_key(int32_t i) const {
    const double dx = points_[i].x - centre_x_, dy = points_[i].y - centre_y_;
    const double sum = std::abs(dx) + std::abs(dy);
    const double p = sum > 0 ? dx / sum : 0.0;
    const double angle = (dy > 0 ? 3.0 - p : 1.0 + p) / 4.0;  // [0, 1)
    return static_cast<size_t>(std::floor(angle * static_cast<double>(hash_.size()))) % hash_.size();
  }

  const std::vector<PixelPoint>& points_;
  std::array<int32_t, 3> seed_{};
  std::vector<int32_t> order_;
  double centre_x_ = 0, centre_y_ = 0;
  std::vector<int32_t> hull_next_, hull_prev_, hull_triangle_, hash_;
  std::vector<int32_t> corners_;   // 3 per triangle
  std::vector<int32_t> opposite_;  // per half-edge: the twin half-edge in the neighbouring triangle
  std::vector<int32_t> flip_stack_;
};

}  // namespace

std::vector<std::array<int32_t, 3>> delaunay_triangles(const std::vector<PixelPoint>& points) {
  return Sweep(points).run();
}

}  // namespace endoddc::data

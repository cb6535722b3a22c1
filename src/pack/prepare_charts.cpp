// Chart preparation (prepare_charts.h). The orientation is the minimum-area enclosing rectangle
// by rotating calipers: such a rectangle has a side on an edge of the convex hull (Freeman and
// Shapira, "Determining the Minimum-Area Encasing Rectangle for an Arbitrary Closed Curve",
// CACM 18(7), 1975; Toussaint, "Solving Geometric Problems with the Rotating Calipers",
// MELECON 1983), so each hull edge's direction is tried.
#include "pack/prepare_charts.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "geometry/convex_hull.h"
#include "geometry/coverage.h"

namespace lightbake::packing {

namespace {

// A chart is turned only when its best rectangle is under this fraction of the one it has: a
// smaller gain is not worth moving UVs off the unwrap's axes.
constexpr double kTurnWhenAreaBelow = 0.99;
// Bits of a float's significand: chart UVs are rounded to multiples of 2^-kFloatSignificandBits
// of the page side (see orient).
constexpr int kFloatSignificandBits = 24;
// Extents past 2^30 texels (no page is near that) count as 2^30: converting a larger float to
// int is undefined.
constexpr float kLargestExtent = static_cast<float>(1 << 30);
// A triangle too large for a page is scaled to this fraction of the page side, so that
// rounding cannot push it back over.
constexpr float kOversizeScaleMargin = 0.999f;

// Turns the chart to its minimum-area bounding rectangle when that saves enough over the
// rectangle it has, then moves it to whole-texel coordinates just above the origin.
void orient(Chart& chart, float quantaPerTexel) {
  std::vector<glm::dvec2> points(chart.uvs.begin(), chart.uvs.end());
  const std::vector<glm::dvec2> hull = convexHull(std::move(points));
  auto boxArea = [&](const glm::dvec2& axis) {
    const glm::dvec2 normal(-axis.y, axis.x);
    double lo0 = INFINITY, hi0 = -INFINITY, lo1 = INFINITY, hi1 = -INFINITY;
    for (const glm::dvec2& p : hull) {
      lo0 = std::min(lo0, glm::dot(p, axis));
      hi0 = std::max(hi0, glm::dot(p, axis));
      lo1 = std::min(lo1, glm::dot(p, normal));
      hi1 = std::max(hi1, glm::dot(p, normal));
    }
    return (hi0 - lo0) * (hi1 - lo1);
  };
  const double current = boxArea(glm::dvec2(1, 0));
  double best = current;
  glm::dvec2 bestAxis(1, 0);
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const glm::dvec2 edge = hull[(i + 1) % hull.size()] - hull[i];
    const double len = glm::length(edge);
    if (!(len > 0)) continue;
    const double area = boxArea(edge / len);
    if (area < best) {
      best = area;
      bestAxis = edge / len;
    }
  }
  if (best < kTurnWhenAreaBelow * current) {
    const glm::dvec2 normal(-bestAxis.y, bestAxis.x);
    for (glm::vec2& p : chart.uvs) {
      const glm::dvec2 q(p);
      p = glm::vec2(glm::dot(q, bestAxis), glm::dot(q, normal));
    }
  }
  glm::vec2 lo(INFINITY);
  for (const glm::vec2& p : chart.uvs) lo = glm::min(lo, p);
  const glm::vec2 shift = glm::floor(lo);
  // Multiples of 2^-24 of the page size: page offset + local UV, and its division by a
  // power-of-two page size, are then exact in float, so the final UVs cover exactly the
  // footprint that was packed, while slivers keep corners as distinct as float UVs allow.
  for (glm::vec2& p : chart.uvs) p = glm::round((p - shift) * quantaPerTexel) / quantaPerTexel;
}

}  // namespace

// Footprints and their extents count overlaps down to `eps` (footprintEps of the page size), so
// that they hold what the final UVs cover after rounding.
glm::ivec2 extentOf(const Chart& chart, double eps) {
  glm::vec2 hi(0.0f);
  for (const glm::vec2& p : chart.uvs) hi = glm::max(hi, p);
  auto texels = [&](float extent) {
    return std::max(
        1, static_cast<int>(std::min(std::ceil(extent - static_cast<float>(eps)), kLargestExtent)));
  };
  return glm::ivec2(texels(hi.x), texels(hi.y));
}

Bitmap footprintOf(const Chart& chart, double eps) {
  const glm::ivec2 size = extentOf(chart, eps);
  Bitmap b(size.x, size.y);
  for (std::size_t i = 0; i < chart.triangles.size(); ++i)
    forEachCoveredSpan(
        &chart.uvs[3 * i], size.x, size.y, [&](int y, int x0, int x1) { b.set(x0, x1, y); }, eps);
  return b;
}

void splitToFit(Chart chart, int limit, double eps, std::vector<Chart>& out,
                std::vector<std::string>& warnings) {
  int bits = 0;
  while ((1 << bits) < limit) ++bits;
  const float quantaPerTexel = std::ldexp(1.0f, kFloatSignificandBits - bits);
  std::vector<Chart> work{std::move(chart)};
  while (!work.empty()) {
    Chart c = std::move(work.back());
    work.pop_back();
    orient(c, quantaPerTexel);
    const glm::ivec2 size = extentOf(c, eps);
    if (size.x <= limit && size.y <= limit) {
      out.push_back(std::move(c));
      continue;
    }
    const int axis = size.x >= size.y ? 0 : 1;
    const float cut = std::floor(0.5f * static_cast<float>(axis == 0 ? size.x : size.y));
    Chart halves[2];
    for (Chart& h : halves) {
      h.instance = c.instance;
      h.planar = c.planar;
    }
    for (std::size_t i = 0; i < c.triangles.size(); ++i) {
      const float centre =
          (c.uvs[3 * i][axis] + c.uvs[3 * i + 1][axis] + c.uvs[3 * i + 2][axis]) / 3;
      Chart& h = halves[centre < cut ? 0 : 1];
      h.triangles.push_back(c.triangles[i]);
      h.uvs.insert(h.uvs.end(), c.uvs.begin() + 3 * i, c.uvs.begin() + 3 * i + 3);
    }
    if (halves[0].triangles.empty() || halves[1].triangles.empty()) {
      // From the true extent, not the clamped one, so that one scaling fits it.
      glm::vec2 hi(0.0f);
      for (const glm::vec2& p : c.uvs) hi = glm::max(hi, p);
      const float scale = kOversizeScaleMargin * static_cast<float>(limit) / std::max(hi.x, hi.y);
      for (glm::vec2& p : c.uvs) p *= scale;
      warnings.push_back(
          fmt::format("a triangle too large for a {0}x{0} page was given {1:.3g}x "
                      "fewer texels per metre",
                      limit, 1.0f / scale));
      work.push_back(std::move(c));
      continue;
    }
    work.push_back(std::move(halves[1]));
    work.push_back(std::move(halves[0]));
  }
}

}  // namespace lightbake::packing

// Conservative coverage: which texels a triangle in texel space touches. Used by the packer
// (chart footprints), by the atlas measurements and by texel sample generation, so that all
// three agree on what a chart occupies. A scanline walk of the triangle's three edge functions
// (Pineda, "A Parallel Algorithm for Polygon Rasterization", 1988), each texel tested at its
// box corner furthest inside an edge (conservative rasterization as in Hasselgren, Akenine-Moller
// and Ohlsson, "Conservative Rasterization", GPU Gems 2, 2005).
//
// Contract: UVs in texels of a page of width x height texels (texel (x, y) is the square
// [x, x+1] x [y, y+1]); the visitor is called in row order, left to right, for covered texels
// inside the page only. Pure, header-only, never throws.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace lightbake {

// How thin an overlap of triangle and texel may be and still not count, in texels: below the
// float resolution of UVs on pages up to 8192 texels, so rounding never adds a texel.
constexpr double kCoverageEps = 1e-3;
// On pages whose size S is not a power of two the packer's footprints count thinner overlaps,
// so that they hold every texel that a later rasterization of the final UVs covers. Packed UVs
// are exact in texels; the final ones are floats in [0, 1] of the page, half a float step off
// (up to 2^-25 S texels), and turned back into float texels they round again (up to 2^-23 S):
// a corner moves by at most 2^-22 S texels (both axes), and an edge with it. On power-of-two
// pages both steps are exact.
inline double footprintEps(int pageSize) {
  return std::max(0.0, kCoverageEps - std::ldexp(static_cast<double>(pageSize), -22));
}

// Calls visit(y, x0, x1) for every row y of texels that the triangle covers, with the texels
// (x, y), x0 <= x < x1, it covers there: those whose square [x, x+1] x [y, y+1] overlaps the
// triangle's interior (touching only along an edge or at a corner does not count, so charts
// whose borders lie on texel lines do not claim the next row). Texels outside [0, width) x
// [0, height) are skipped. A triangle of zero area covers nothing. Overlaps of up to `eps`
// texels do not count.
template <typename VisitSpan>
void forEachCoveredSpan(const glm::vec2 uvIn[3], int width, int height, VisitSpan visit,
                        double eps = kCoverageEps) {
  // In double, relative to a whole-texel origin near the triangle, so that the answer does not
  // depend on where on a large page the triangle sits.
  const glm::dvec2 origin = glm::floor(glm::dvec2(glm::min(uvIn[0], glm::min(uvIn[1], uvIn[2]))));
  const glm::dvec2 uv[3] = {glm::dvec2(uvIn[0]) - origin, glm::dvec2(uvIn[1]) - origin,
                            glm::dvec2(uvIn[2]) - origin};
  const glm::dvec2 lo = glm::min(uv[0], glm::min(uv[1], uv[2]));
  const glm::dvec2 hi = glm::max(uv[0], glm::max(uv[1], uv[2]));
  const int ox = static_cast<int>(origin.x), oy = static_cast<int>(origin.y);
  const int x0 = std::max(-ox, static_cast<int>(std::floor(lo.x + eps)));
  const int y0 = std::max(-oy, static_cast<int>(std::floor(lo.y + eps)));
  const int x1 = std::min(width - ox, static_cast<int>(std::ceil(hi.x - eps)));
  const int y1 = std::min(height - oy, static_cast<int>(std::ceil(hi.y - eps)));
  // Edge functions, oriented so the interior is positive whatever the winding.
  const double area =
      (uv[1].x - uv[0].x) * (uv[2].y - uv[0].y) - (uv[2].x - uv[0].x) * (uv[1].y - uv[0].y);
  if (!(std::abs(area) > 0.0)) return;
  const double s = area > 0 ? 1.0 : -1.0;
  glm::dvec2 normal[3];
  double offset[3];
  for (int e = 0; e < 3; ++e) {
    const glm::dvec2 a = uv[e], b = uv[(e + 1) % 3];
    normal[e] = s * glm::dvec2(a.y - b.y, b.x - a.x);  // inward
    const double len = glm::length(normal[e]);
    if (!(len > 0)) return;
    normal[e] /= len;
    offset[e] = -glm::dot(normal[e], a);
  }
  for (int y = y0; y < y1; ++y) {
    // Whether texel x overlaps the inside of edge e: the box corner furthest inside it is.
    auto inside = [&](int e, int x) {
      const double cx = normal[e].x > 0 ? x + 1.0 : static_cast<double>(x);
      const double cy = normal[e].y > 0 ? y + 1.0 : static_cast<double>(y);
      return normal[e].x * cx + normal[e].y * cy + offset[e] > eps;
    };
    // Per edge the test is monotone in x (rounding keeps it so), so the texels that pass all
    // three form one span: each edge moves one end, from where its line crosses the row,
    // stepped until the test itself agrees.
    int begin = x0, end = x1;
    for (int e = 0; e < 3 && begin < end; ++e) {
      const double nx = normal[e].x;
      if (nx == 0.0) {
        if (!inside(e, begin)) end = begin;
        continue;
      }
      const double cy = normal[e].y > 0 ? y + 1.0 : static_cast<double>(y);
      const double cross = (eps - normal[e].y * cy - offset[e]) / nx - (nx > 0 ? 1.0 : 0.0);
      const double clamped = std::min(std::max(cross, begin - 1.0), end + 1.0);
      int x = static_cast<int>(std::floor(clamped));
      if (nx > 0) {
        // Passes from some x on: the first that passes, within [begin, end].
        x = std::min(std::max(x, begin), end);
        while (x > begin && inside(e, x - 1)) --x;
        while (x < end && !inside(e, x)) ++x;
        begin = x;
      } else {
        // Passes up to some x: one past the last that passes, within [begin, end].
        x = std::min(std::max(x + 1, begin), end);
        while (x < end && inside(e, x)) ++x;
        while (x > begin && !inside(e, x - 1)) --x;
        end = x;
      }
    }
    if (begin < end) visit(y + oy, begin + ox, end + ox);
  }
}

// Calls visit(x, y) for every texel (x, y) the triangle covers (see forEachCoveredSpan).
template <typename Visit>
void forEachCoveredTexel(const glm::vec2 uvIn[3], int width, int height, Visit visit,
                         double eps = kCoverageEps) {
  forEachCoveredSpan(
      uvIn, width, height,
      [&](int y, int x0, int x1) {
        for (int x = x0; x < x1; ++x) visit(x, y);
      },
      eps);
}

}  // namespace lightbake

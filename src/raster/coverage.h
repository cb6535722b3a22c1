// Conservative coverage: which texels a triangle in texel space touches. Used by the packer
// (chart footprints), by the atlas measurements and by texel sample generation, so that all
// three agree on what a chart occupies.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace lightbake {

// Calls visit(x, y) for every texel (x, y) whose square [x, x+1] x [y, y+1] overlaps the
// triangle's interior (touching only along an edge or at a corner does not count, so charts
// whose borders lie on texel lines do not claim the next row). Texels outside [0, width) x
// [0, height) are skipped. A triangle of zero area covers nothing.
template <typename Visit>
void forEachCoveredTexel(const glm::vec2 uvIn[3], int width, int height, Visit visit) {
  // Below float resolution of UVs on pages up to 8192 texels.
  constexpr double kEps = 1e-3;
  // In double, relative to a whole-texel origin near the triangle, so that the answer does not
  // depend on where on a large page the triangle sits.
  const glm::dvec2 origin = glm::floor(glm::dvec2(glm::min(uvIn[0], glm::min(uvIn[1], uvIn[2]))));
  const glm::dvec2 uv[3] = {glm::dvec2(uvIn[0]) - origin, glm::dvec2(uvIn[1]) - origin,
                            glm::dvec2(uvIn[2]) - origin};
  const glm::dvec2 lo = glm::min(uv[0], glm::min(uv[1], uv[2]));
  const glm::dvec2 hi = glm::max(uv[0], glm::max(uv[1], uv[2]));
  const int ox = static_cast<int>(origin.x), oy = static_cast<int>(origin.y);
  const int x0 = std::max(-ox, static_cast<int>(std::floor(lo.x + kEps)));
  const int y0 = std::max(-oy, static_cast<int>(std::floor(lo.y + kEps)));
  const int x1 = std::min(width - ox, static_cast<int>(std::ceil(hi.x - kEps)));
  const int y1 = std::min(height - oy, static_cast<int>(std::ceil(hi.y - kEps)));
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
    for (int x = x0; x < x1; ++x) {
      bool overlaps = true;
      for (int e = 0; e < 3 && overlaps; ++e) {
        // The box corner furthest inside this edge.
        const double cx = normal[e].x > 0 ? x + 1.0 : static_cast<double>(x);
        const double cy = normal[e].y > 0 ? y + 1.0 : static_cast<double>(y);
        overlaps = normal[e].x * cx + normal[e].y * cy + offset[e] > kEps;
      }
      if (overlaps) visit(x + ox, y + oy);
    }
  }
}

}  // namespace lightbake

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
void forEachCoveredTexel(const glm::vec2 uv[3], int width, int height, Visit visit) {
  constexpr float kEps = 1e-4f;
  const glm::vec2 lo = glm::min(uv[0], glm::min(uv[1], uv[2]));
  const glm::vec2 hi = glm::max(uv[0], glm::max(uv[1], uv[2]));
  const int x0 = std::max(0, static_cast<int>(std::floor(lo.x + kEps)));
  const int y0 = std::max(0, static_cast<int>(std::floor(lo.y + kEps)));
  const int x1 = std::min(width, static_cast<int>(std::ceil(hi.x - kEps)));
  const int y1 = std::min(height, static_cast<int>(std::ceil(hi.y - kEps)));
  // Edge functions, oriented so the interior is positive whatever the winding.
  const float area = (uv[1].x - uv[0].x) * (uv[2].y - uv[0].y) -
                     (uv[2].x - uv[0].x) * (uv[1].y - uv[0].y);
  if (!(std::abs(area) > 0.0f)) return;
  const float s = area > 0 ? 1.0f : -1.0f;
  glm::vec2 normal[3];
  float offset[3];
  for (int e = 0; e < 3; ++e) {
    const glm::vec2 a = uv[e], b = uv[(e + 1) % 3];
    normal[e] = s * glm::vec2(a.y - b.y, b.x - a.x);  // inward
    const float len = glm::length(normal[e]);
    normal[e] /= len;
    offset[e] = -glm::dot(normal[e], a);
  }
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      bool overlaps = true;
      for (int e = 0; e < 3 && overlaps; ++e) {
        // The box corner furthest inside this edge.
        const float cx = normal[e].x > 0 ? x + 1.0f : static_cast<float>(x);
        const float cy = normal[e].y > 0 ? y + 1.0f : static_cast<float>(y);
        overlaps = normal[e].x * cx + normal[e].y * cy + offset[e] > kEps;
      }
      if (overlaps) visit(x, y);
    }
  }
}

}  // namespace lightbake

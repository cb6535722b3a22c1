#include "bake/texel_links.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace lightbake {

namespace {
// Both ends of a link's segment are lifted off their surfaces by this share of their distance
// (at least the ray offset): on a curved chart the chord between two samples then stays above
// the surface it spans (a sagitta is far less than that at any sane tessellation), while a wall
// standing on the surface still cuts it.
constexpr float kLiftPerGap = 0.25f;
}  // namespace

std::vector<std::vector<std::uint8_t>> linkTexels(const Atlas& atlas, const RayTracer& tracer,
                                                  const std::vector<TexelSamples>& pages) {
  std::vector<std::vector<std::uint8_t>> links(pages.size());
  for (std::size_t p = 0; p < pages.size(); ++p) {
    const TexelSamples& s = pages[p];
    links[p].assign(s.triangle.size(), 0);
    auto chartOf = [&](std::size_t i) {
      return s.triangle[i] < 0
                 ? -1
                 : atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
    };
    // Both ends lifted by kLiftPerGap of their distance.
    auto sees = [&](std::size_t a, std::size_t b) {
      const float gap = glm::length(s.position[b] - s.position[a]);
      const float liftA = std::max(tracer.originOffset(s.position[a]), kLiftPerGap * gap);
      const float liftB = std::max(tracer.originOffset(s.position[b]), kLiftPerGap * gap);
      const glm::vec3 from = s.position[a] + liftA * s.geometricNormal[a];
      const glm::vec3 to = s.position[b] + liftB * s.geometricNormal[b];
      const glm::vec3 d = to - from;
      const float length = glm::length(d);
      return !(length > 0) || !tracer.occluded(from, d / length, 0.0f, length);
    };
    tbb::parallel_for(tbb::blocked_range<int>(0, s.height),
                      [&](const tbb::blocked_range<int>& rows) {
                        const TracingFloatMode floatMode;
                        for (int y = rows.begin(); y != rows.end(); ++y)
                          for (int x = 0; x < s.width; ++x) {
                            const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
                            const int chart = chartOf(i);
                            if (chart < 0) continue;
                            std::uint8_t bits = 0;
                            if (x + 1 < s.width && chartOf(i + 1) == chart && sees(i, i + 1))
                              bits |= 1;
                            const std::size_t below = i + static_cast<std::size_t>(s.width);
                            if (y + 1 < s.height && chartOf(below) == chart && sees(i, below))
                              bits |= 2;
                            links[p][i] = bits;
                          }
                      });
  }
  return links;
}

}  // namespace lightbake

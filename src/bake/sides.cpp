#include "bake/sides.h"

#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/math.h"

namespace lightbake {
namespace {

constexpr int kTexelsPerChart = 32;
constexpr int kRaysPerSide = 8;
// The back must see this share of all rays cast on one side more than the front.
constexpr double kBackMargin = 0.25;

// Cosine-distributed directions around +Z from the 2D Hammersley set: (i + 1/2) / n and the
// radical inverse of i.
std::vector<glm::vec3> fixedDirections() {
  std::vector<glm::vec3> out;
  for (int i = 0; i < kRaysPerSide; ++i) {
    const float u = (static_cast<float>(i) + 0.5f) / kRaysPerSide;
    unsigned bits = static_cast<unsigned>(i);
    float v = 0.0f, scale = 0.5f;
    for (; bits; bits >>= 1, scale *= 0.5f) v += scale * static_cast<float>(bits & 1u);
    const float r = std::sqrt(u), phi = 2.0f * static_cast<float>(kPi) * v;
    out.emplace_back(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0f, 1.0f - u)));
  }
  return out;
}

struct TexelRef {
  std::uint32_t page;
  std::size_t index;
};

}  // namespace

std::vector<std::uint8_t> chooseBackCharts(const Scene& scene, const Atlas& atlas,
                                           const RayTracer& tracer,
                                           const std::vector<TexelSamples>& pages,
                                           DoubleSided mode) {
  const std::size_t charts = atlas.charts.charts.size();
  std::vector<std::uint8_t> back(charts, 0);
  if (mode != DoubleSided::Auto) return back;
  auto chartOf = [&](std::int32_t triangle) {
    return atlas.charts.chartOfTriangle[static_cast<std::size_t>(triangle)];
  };
  // The texels of each double-sided chart, in page order.
  std::vector<std::vector<TexelRef>> texels(charts);
  for (std::uint32_t p = 0; p < pages.size(); ++p)
    for (std::size_t i = 0; i < pages[p].triangle.size(); ++i) {
      const std::int32_t t = pages[p].triangle[i];
      if (t < 0 ||
          !scene.materials[scene.triangleMaterial[static_cast<std::size_t>(t)]].doubleSided)
        continue;
      const std::int32_t c = chartOf(t);
      if (c >= 0 && static_cast<std::size_t>(c) < charts)
        texels[static_cast<std::size_t>(c)].push_back({p, i});
    }
  const std::vector<glm::vec3> directions = fixedDirections();
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, charts, 1),
      [&](const tbb::blocked_range<std::size_t>& range) {
        const TracingFloatMode floatMode;
        for (std::size_t c = range.begin(); c != range.end(); ++c) {
          const std::vector<TexelRef>& mine = texels[c];
          if (mine.empty()) continue;
          const std::size_t count = std::min<std::size_t>(mine.size(), kTexelsPerChart);
          int seen[2] = {0, 0};  // front, back
          for (std::size_t k = 0; k < count; ++k) {
            const TexelRef& ref = mine[k * mine.size() / count];
            const TexelSamples& s = pages[ref.page];
            const glm::vec3 n = s.geometricNormal[ref.index];
            const glm::vec3 helper = std::abs(n.x) > 0.5f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
            const glm::vec3 tu = glm::normalize(glm::cross(helper, n));
            const glm::vec3 tv = glm::cross(n, tu);
            for (int side = 0; side < 2; ++side) {
              const float sign = side == 0 ? 1.0f : -1.0f;
              const glm::vec3 p = s.position[ref.index];
              const glm::vec3 origin = p + sign * tracer.originOffset(p) * n;
              for (const glm::vec3& d : directions) {
                const glm::vec3 w = d.x * tu + d.y * tv + sign * d.z * n;
                const RayTracer::Hit hit =
                    tracer.intersect(origin, w, 0.0f, std::numeric_limits<float>::infinity());
                if (hit.triangle >= 0) ++seen[side];
              }
            }
          }
          const double rays = static_cast<double>(count) * kRaysPerSide;
          back[c] = seen[1] - seen[0] >= kBackMargin * rays ? 1 : 0;
        }
      });
  return back;
}

void turnToBack(const Atlas& atlas, const std::vector<std::uint8_t>& back,
                std::vector<TexelSamples>& pages) {
  auto turned = [&](std::int32_t triangle) {
    if (triangle < 0) return false;
    const std::int32_t c = atlas.charts.chartOfTriangle[static_cast<std::size_t>(triangle)];
    return c >= 0 && static_cast<std::size_t>(c) < back.size() && back[static_cast<std::size_t>(c)];
  };
  for (TexelSamples& s : pages) {
    for (std::size_t i = 0; i < s.triangle.size(); ++i)
      if (turned(s.triangle[i])) {
        s.normal[i] = -s.normal[i];
        s.geometricNormal[i] = -s.geometricNormal[i];
      }
    for (std::size_t k = 0; k < s.subTriangle.size(); ++k)
      if (turned(s.subTriangle[k])) {
        s.subNormal[k] = -s.subNormal[k];
        s.subGeometricNormal[k] = -s.subGeometricNormal[k];
      }
  }
}

}  // namespace lightbake

// Atlas measurements, from the final UVs alone: density and stretch per triangle (of those with
// UV area: hidden ones are counted apart), and overlap and padding by rasterizing every chart
// again with the same conservative coverage.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include <lightbake/pack.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "geometry/adjacency.h"
#include "geometry/coverage.h"
#include "geometry/distortion.h"

namespace lightbake {

namespace {

// Texels of a chart (owner >= 0) with another chart's texel within `padding` texels (in x and
// in y): some other chart lies in the window exactly where the window's least or greatest
// owner differs from the texel's own. Both are separable: the minima and maxima over each
// texel's row window (2 padding + 1 reads), then over those in its column window, rows in
// parallel.
long long paddingViolations(const std::vector<std::int32_t>& owner, int w, int h, int padding) {
  constexpr std::int32_t kNoChart = -1;
  const auto index = [w](int x, int y) { return static_cast<std::size_t>(y) * w + x; };
  std::vector<std::int32_t> rowLo(owner.size()), rowHi(owner.size());
  tbb::parallel_for(0, h, [&](int y) {
    for (int x = 0; x < w; ++x) {
      std::int32_t lo = std::numeric_limits<std::int32_t>::max(), hi = kNoChart;
      for (int xx = std::max(0, x - padding); xx <= std::min(w - 1, x + padding); ++xx) {
        const std::int32_t o = owner[index(xx, y)];
        if (o == kNoChart) continue;
        lo = std::min(lo, o);
        hi = std::max(hi, o);
      }
      rowLo[index(x, y)] = lo;
      rowHi[index(x, y)] = hi;
    }
  });
  return tbb::parallel_reduce(
      tbb::blocked_range<int>(0, h), 0LL,
      [&](const tbb::blocked_range<int>& rows, long long count) {
        for (int y = rows.begin(); y != rows.end(); ++y)
          for (int x = 0; x < w; ++x) {
            const std::int32_t o = owner[index(x, y)];
            if (o == kNoChart) continue;
            std::int32_t lo = o, hi = o;
            for (int yy = std::max(0, y - padding); yy <= std::min(h - 1, y + padding); ++yy) {
              lo = std::min(lo, rowLo[index(x, yy)]);
              hi = std::max(hi, rowHi[index(x, yy)]);
            }
            count += lo != o || hi != o;
          }
        return count;
      },
      std::plus<long long>());
}

}  // namespace

AtlasStats measureAtlas(const Scene& scene, const Atlas& atlas, int padding) {
  AtlasStats s;
  s.charts = atlas.charts.charts.size();
  s.pages = atlas.pages.size();
  for (const PageSize& p : atlas.pages) s.pageTexels += static_cast<long long>(p.width) * p.height;
  const std::size_t n = scene.triangles.size();
  const auto& uv = atlas.uvs.cornerUVs;

  auto texelsOf = [&](std::size_t t, glm::dvec2 out[3]) {
    const PageSize& page = atlas.pages[static_cast<std::size_t>(atlas.uvs.trianglePage[t])];
    for (int k = 0; k < 3; ++k)
      out[k] = glm::dvec2(uv[3 * t + k]) * glm::dvec2(page.width, page.height);
  };

  double area = 0.0, uvArea = 0.0, densitySum = 0.0, densitySq = 0.0, stretchSum = 0.0;
  for (std::size_t t = 0; t < n; ++t) {
    for (int k = 0; k < 3; ++k) {
      const glm::vec2 p = uv[3 * t + k];
      if (!(p.x >= 0 && p.x <= 1 && p.y >= 0 && p.y <= 1)) ++s.uvsOutside;
    }
    if (scene.triangleDegenerate[t]) {
      ++s.degenerateTriangles;
      continue;
    }
    // An instance without a light map (receiveLightmap off) has no UVs to measure.
    if (!scene.instances[scene.triangleInstance[t]].receiveLightmap) continue;
    const glm::uvec3 v = scene.triangles[t];
    const glm::dvec3 p[3] = {glm::dvec3(scene.positions[v.x]), glm::dvec3(scene.positions[v.y]),
                             glm::dvec3(scene.positions[v.z])};
    glm::dvec2 q[3];
    texelsOf(t, q);
    const double a = 0.5 * glm::length(glm::cross(p[1] - p[0], p[2] - p[0]));
    const glm::dvec2 e1 = q[1] - q[0], e2 = q[2] - q[0];
    const double triangleUVArea = 0.5 * std::abs(e1.x * e2.y - e1.y * e2.x);
    // A hidden triangle (no chart), or one whose UVs collapsed onto a point (a hidden one read
    // back from a baked file), has no texels and so no density: its area is counted apart
    // rather than as a density of 0.
    const bool hidden = t < scene.triangleHidden.size() && scene.triangleHidden[t];
    if (hidden || triangleUVArea == 0.0) {
      ++s.hiddenTriangles;
      s.hiddenArea += a;
      if (!hidden) ++s.degenerateUVs;
      continue;
    }
    uvArea += triangleUVArea;
    const Distortion d = triangleDistortion(p, q);
    const double scale = scene.instances[scene.triangleInstance[t]].texelScale;
    const double density = d.density() / scale;
    area += a;
    densitySum += a * density;
    densitySq += a * density * density;
    const double stretch = std::isfinite(d.stretch()) ? d.stretch() : 1e9;
    stretchSum += a * stretch;
    s.stretchMax = std::max(s.stretchMax, stretch);
  }
  if (area > 0) {
    s.densityMean = densitySum / area;
    const double variance = std::max(0.0, densitySq / area - s.densityMean * s.densityMean);
    s.densityCV = s.densityMean > 0 ? std::sqrt(variance) / s.densityMean : 0.0;
    s.stretchMean = stretchSum / area;
  }
  s.utilization = s.pageTexels > 0 ? uvArea / static_cast<double>(s.pageTexels) : 0.0;

  // Seams: interior edges whose two sides are in different charts.
  const Adjacency adj = buildAdjacency(scene);
  double seam = 0.0, interior = 0.0;
  for (std::size_t t = 0; t < n; ++t)
    for (int e = 0; e < 3; ++e) {
      const std::int32_t u = adj.neighbour[t][e];
      if (u < static_cast<std::int32_t>(t)) continue;  // each edge once; borders skipped
      const double len = glm::length(glm::dvec3(scene.positions[scene.triangles[t][(e + 1) % 3]]) -
                                     glm::dvec3(scene.positions[scene.triangles[t][e]]));
      interior += len;
      if (atlas.charts.chartOfTriangle[t] != atlas.charts.chartOfTriangle[u]) seam += len;
    }
  s.seamLengthRatio = interior > 0 ? seam / interior : 0.0;

  // Overlap and padding, page by page.
  std::vector<std::vector<std::size_t>> trianglesOfPage(atlas.pages.size());
  for (std::size_t t = 0; t < n; ++t)
    if (!scene.triangleDegenerate[t] && atlas.charts.chartOfTriangle[t] >= 0)
      trianglesOfPage[static_cast<std::size_t>(atlas.uvs.trianglePage[t])].push_back(t);
  for (std::size_t p = 0; p < atlas.pages.size(); ++p) {
    const int w = atlas.pages[p].width, h = atlas.pages[p].height;
    std::vector<std::int32_t> owner(static_cast<std::size_t>(w) * h, -1);
    std::vector<std::uint8_t> shared(owner.size(), 0);
    for (std::size_t t : trianglesOfPage[p]) {
      glm::dvec2 q[3];
      texelsOf(t, q);
      const glm::vec2 f[3] = {glm::vec2(q[0]), glm::vec2(q[1]), glm::vec2(q[2])};
      const std::int32_t chart = atlas.charts.chartOfTriangle[t];
      forEachCoveredTexel(f, w, h, [&](int x, int y) {
        std::int32_t& o = owner[static_cast<std::size_t>(y) * w + x];
        if (o >= 0 && o != chart)
          shared[static_cast<std::size_t>(y) * w + x] = 1;
        else
          o = chart;
      });
    }
    for (std::uint8_t x : shared) s.overlappingTexels += x;
    s.paddingViolations += paddingViolations(owner, w, h, padding);
  }
  return s;
}

}  // namespace lightbake

// Texel samples: per covered texel of every page, the point of the surface it stands for. A texel
// takes the triangle that covers it conservatively (geometry/coverage.h) and comes nearest its
// centre, at that nearest point (Ericson, "Real-Time Collision Detection", 2004, 5.1.5), so
// texels on a chart's border sample its edge rather than empty space; supersampled texels do the
// same per sub-sample within the centre's chart.
#include <lightbake/raster.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/huge_pages.h"
#include "geometry/coverage.h"

namespace lightbake {

namespace {

// Barycentric coordinates of the point of triangle (a, b, c) nearest `p` (all 2D, double).
glm::dvec3 closestBarycentric(const glm::dvec2& p, const glm::dvec2& a, const glm::dvec2& b,
                              const glm::dvec2& c) {
  // Ericson, Real-Time Collision Detection, 5.1.5, in 2D.
  const glm::dvec2 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const glm::dvec2 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const glm::dvec2 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

// One triangle as the sampler sees it: corners in texel space and in the world, and what a
// barycentric point of it gives.
struct TexelTriangle {
  const Scene& scene;
  glm::dvec2 uv[3];
  glm::uvec3 v;
  glm::dvec3 p0, p1, p2, geometricNormal;

  TexelTriangle(const Scene& s, const Atlas& atlas, std::size_t t, const glm::vec2& pageSize)
      : scene(s), v(s.triangles[t]) {
    // Scaled in float, as the packer and the coverage test scale them, so all agree to the bit.
    for (int k = 0; k < 3; ++k) uv[k] = glm::dvec2(atlas.uvs.cornerUVs[3 * t + k] * pageSize);
    p0 = glm::dvec3(s.positions[v.x]);
    p1 = glm::dvec3(s.positions[v.y]);
    p2 = glm::dvec3(s.positions[v.z]);
    geometricNormal = glm::normalize(glm::cross(p1 - p0, p2 - p0));
  }

  // The point of the triangle nearest `target` (texel space): its barycentrics and how far it is.
  glm::dvec3 nearest(const glm::dvec2& target, double& distance) const {
    const glm::dvec3 bary = closestBarycentric(target, uv[0], uv[1], uv[2]);
    distance = glm::length(bary.x * uv[0] + bary.y * uv[1] + bary.z * uv[2] - target);
    return bary;
  }

  void write(const glm::dvec3& bary, glm::vec3& position, glm::vec3& normal,
             glm::vec3& faceNormal) const {
    position = glm::vec3(bary.x * p0 + bary.y * p1 + bary.z * p2);
    const glm::vec3 n = static_cast<float>(bary.x) * scene.normals[v.x] +
                        static_cast<float>(bary.y) * scene.normals[v.y] +
                        static_cast<float>(bary.z) * scene.normals[v.z];
    const float len = glm::length(n);
    const glm::vec3 g(geometricNormal);
    normal = len > 0 ? n / len : g;
    // A shading normal behind its face (normals that disagree with the winding) would send
    // every path into the surface: mirror it through the face's plane to the front.
    if (const float behind = glm::dot(normal, g); behind < 0) normal -= 2.0f * behind * g;
    faceNormal = g;
  }
};

// Degenerate triangles and those left out of every chart get no texels.
bool coversTexels(const Scene& scene, const Atlas& atlas, std::size_t t) {
  return !scene.triangleDegenerate[t] && atlas.charts.chartOfTriangle[t] >= 0;
}

}  // namespace

std::vector<TexelSamples> rasterizeTexels(const Scene& scene, const Atlas& atlas, int supersample) {
  const int n2 = std::max(1, supersample) * std::max(1, supersample);
  std::vector<TexelSamples> pages(atlas.pages.size());
  std::vector<std::vector<double>> best(atlas.pages.size());
  for (std::size_t p = 0; p < pages.size(); ++p) {
    TexelSamples& s = pages[p];
    s.width = atlas.pages[p].width;
    s.height = atlas.pages[p].height;
    const std::size_t n = static_cast<std::size_t>(s.width) * s.height;
    assignLarge(s.triangle, n, -1);
    assignLarge(s.position, n, glm::vec3(0.0f));
    assignLarge(s.normal, n, glm::vec3(0.0f));
    assignLarge(s.geometricNormal, n, glm::vec3(0.0f));
    assignLarge(best[p], n, std::numeric_limits<double>::infinity());
  }
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (!coversTexels(scene, atlas, t)) continue;
    const auto page = static_cast<std::size_t>(atlas.uvs.trianglePage[t]);
    TexelSamples& s = pages[page];
    const TexelTriangle tri(scene, atlas, t, glm::vec2(s.width, s.height));
    const glm::vec2 uv[3] = {glm::vec2(tri.uv[0]), glm::vec2(tri.uv[1]), glm::vec2(tri.uv[2])};
    forEachCoveredTexel(uv, s.width, s.height, [&](int x, int y) {
      double distance = 0.0;
      const glm::dvec3 bary = tri.nearest(glm::dvec2(x + 0.5, y + 0.5), distance);
      const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
      // Strictly nearer wins; triangles come in index order, so ties keep the lower index.
      if (!(distance < best[page][i])) return;
      best[page][i] = distance;
      s.triangle[i] = static_cast<std::int32_t>(t);
      tri.write(bary, s.position[i], s.normal[i], s.geometricNormal[i]);
    });
  }
  if (n2 == 1) return pages;

  // Sub-samples: a second sweep once every texel's chart is known (its centre's), so that a
  // texel's sub-samples never land on another chart that happens to touch it too.
  for (std::size_t p = 0; p < pages.size(); ++p) {
    TexelSamples& s = pages[p];
    const std::size_t n = s.triangle.size() * static_cast<std::size_t>(n2);
    s.supersample = supersample;
    assignLarge(s.subTriangle, n, -1);
    assignLarge(s.subPosition, n, glm::vec3(0.0f));
    assignLarge(s.subNormal, n, glm::vec3(0.0f));
    assignLarge(s.subGeometricNormal, n, glm::vec3(0.0f));
    assignLarge(best[p], n, std::numeric_limits<double>::infinity());
  }
  const double step = 1.0 / supersample;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (!coversTexels(scene, atlas, t)) continue;
    const auto page = static_cast<std::size_t>(atlas.uvs.trianglePage[t]);
    TexelSamples& s = pages[page];
    const std::int32_t chart = atlas.charts.chartOfTriangle[t];
    const TexelTriangle tri(scene, atlas, t, glm::vec2(s.width, s.height));
    const glm::vec2 uv[3] = {glm::vec2(tri.uv[0]), glm::vec2(tri.uv[1]), glm::vec2(tri.uv[2])};
    forEachCoveredTexel(uv, s.width, s.height, [&](int x, int y) {
      const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
      if (atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])] != chart) return;
      for (int row = 0; row < supersample; ++row)
        for (int column = 0; column < supersample; ++column) {
          const std::size_t k = i * static_cast<std::size_t>(n2) +
                                static_cast<std::size_t>(row * supersample + column);
          double distance = 0.0;
          const glm::dvec3 bary =
              tri.nearest(glm::dvec2(x + (column + 0.5) * step, y + (row + 0.5) * step), distance);
          // The centre's rule: strictly nearer wins, ties keep the lower triangle index.
          if (!(distance < best[page][k])) continue;
          best[page][k] = distance;
          s.subTriangle[k] = static_cast<std::int32_t>(t);
          tri.write(bary, s.subPosition[k], s.subNormal[k], s.subGeometricNormal[k]);
        }
    });
  }
  return pages;
}

}  // namespace lightbake

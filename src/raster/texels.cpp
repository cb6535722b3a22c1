#include <lightbake/raster.h>

#include <cmath>
#include <limits>

#include "raster/coverage.h"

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

}  // namespace

std::vector<TexelSamples> rasterizeTexels(const Scene& scene, const Atlas& atlas) {
  std::vector<TexelSamples> pages(atlas.pages.size());
  std::vector<std::vector<double>> best(atlas.pages.size());
  for (std::size_t p = 0; p < pages.size(); ++p) {
    TexelSamples& s = pages[p];
    s.width = atlas.pages[p].width;
    s.height = atlas.pages[p].height;
    const std::size_t n = static_cast<std::size_t>(s.width) * s.height;
    s.triangle.assign(n, -1);
    s.position.assign(n, glm::vec3(0.0f));
    s.normal.assign(n, glm::vec3(0.0f));
    s.geometricNormal.assign(n, glm::vec3(0.0f));
    best[p].assign(n, std::numeric_limits<double>::infinity());
  }
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t] || atlas.charts.chartOfTriangle[t] < 0) continue;
    const auto page = static_cast<std::size_t>(atlas.uvs.trianglePage[t]);
    TexelSamples& s = pages[page];
    const glm::vec2 size(s.width, s.height);
    const glm::vec2 uv[3] = {atlas.uvs.cornerUVs[3 * t] * size,
                             atlas.uvs.cornerUVs[3 * t + 1] * size,
                             atlas.uvs.cornerUVs[3 * t + 2] * size};
    const glm::uvec3 v = scene.triangles[t];
    const glm::dvec3 p0(scene.positions[v.x]), p1(scene.positions[v.y]), p2(scene.positions[v.z]);
    const glm::dvec3 ng = glm::normalize(glm::cross(p1 - p0, p2 - p0));
    forEachCoveredTexel(uv, s.width, s.height, [&](int x, int y) {
      const glm::dvec2 centre(x + 0.5, y + 0.5);
      const glm::dvec3 bary =
          closestBarycentric(centre, glm::dvec2(uv[0]), glm::dvec2(uv[1]), glm::dvec2(uv[2]));
      const glm::dvec2 onTriangle =
          bary.x * glm::dvec2(uv[0]) + bary.y * glm::dvec2(uv[1]) + bary.z * glm::dvec2(uv[2]);
      const double distance = glm::length(onTriangle - centre);
      const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
      // Strictly nearer wins; triangles come in index order, so ties keep the lower index.
      if (!(distance < best[page][i])) return;
      best[page][i] = distance;
      s.triangle[i] = static_cast<std::int32_t>(t);
      s.position[i] = glm::vec3(bary.x * p0 + bary.y * p1 + bary.z * p2);
      const glm::vec3 n = static_cast<float>(bary.x) * scene.normals[v.x] +
                          static_cast<float>(bary.y) * scene.normals[v.y] +
                          static_cast<float>(bary.z) * scene.normals[v.z];
      const float len = glm::length(n);
      s.normal[i] = len > 0 ? n / len : glm::vec3(ng);
      s.geometricNormal[i] = glm::vec3(ng);
    });
  }
  return pages;
}

}  // namespace lightbake

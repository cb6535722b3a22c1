// Texel samples: where on the scene each light-map texel is, found by conservative coverage of
// every triangle's light-map UVs.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/pack.h>

namespace lightbake {

// One page of samples, row-major, `width * height` entries each.
struct TexelSamples {
  int width = 0, height = 0;
  std::vector<std::int32_t> triangle;      // Scene triangle, -1 where no triangle touches
  std::vector<glm::vec3> position;         // world space, on the triangle
  std::vector<glm::vec3> normal;           // unit shading normal, interpolated
  std::vector<glm::vec3> geometricNormal;  // unit, facing the triangle's front
};

// For every texel a triangle touches (conservative coverage), the point of the triangle
// nearest the texel's centre in UV space: the centre itself when the triangle contains it,
// otherwise clamped onto the triangle. Where several triangles of a chart touch a texel, the
// one nearest the centre wins (ties: the lower triangle index), so the result does not depend
// on thread count or order.
std::vector<TexelSamples> rasterizeTexels(const Scene& scene, const Atlas& atlas);

}  // namespace lightbake

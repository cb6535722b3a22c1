// Texel samples: where on the scene each light-map texel is, found by conservative coverage of
// every triangle's light-map UVs.
//
// Contract: rasterizeTexels returns one TexelSamples per atlas page, of that page's size, with
// world positions in metres and unit normals; it reads the scene and atlas only, never throws
// for a scene and atlas that belong together, and its result does not depend on thread count.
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

  // Supersampling: with supersample N > 1, every texel also has N x N sub-samples at the centres
  // of an N x N grid over its square (sub-sample s = row * N + column, rows along +v), so that
  // light can be averaged over the texel's area rather than read at one point (anti-aliased
  // shadow edges). Texel i's sub-samples are entries [i N^2, (i + 1) N^2) of the sub arrays;
  // the arrays are empty when N is 1. The centre arrays above stay as they are: texel links,
  // validity and the denoiser work on one point per texel.
  int supersample = 1;
  std::vector<std::int32_t> subTriangle;  // -1 where the texel is not covered
  std::vector<glm::vec3> subPosition, subNormal, subGeometricNormal;

  int subSamplesPerTexel() const { return supersample * supersample; }
};

// For every texel a triangle touches (conservative coverage), the point of the triangle
// nearest the texel's centre in UV space: the centre itself when the triangle contains it,
// otherwise clamped onto the triangle. Where several triangles of a chart touch a texel, the
// one nearest the centre wins (ties: the lower triangle index), so the result does not depend
// on thread count or order.
//
// With `supersample` N > 1 each covered texel also gets N x N sub-samples by the same rule,
// among the triangles of the centre's chart that touch the texel: the sub-point itself on the
// triangle containing it, else clamped onto the nearest one, so that a sub-point beyond the
// chart's border still lies on the chart's surface (never off it, never another chart's).
// Memory for the samples grows by N^2.
std::vector<TexelSamples> rasterizeTexels(const Scene& scene, const Atlas& atlas,
                                          int supersample = 1);

}  // namespace lightbake

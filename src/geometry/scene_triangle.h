// A Scene triangle's corners in double precision, its unit normal and its area, from its
// world-space positions: what the unwrap's passes and the surface finder each need.
//
// Contract: t indexes Scene::triangles, k is 0, 1 or 2. Pure, never throws.
#pragma once

#include <cstdint>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

namespace lightbake {

inline glm::dvec3 triangleCorner(const Scene& scene, std::uint32_t t, int k) {
  return glm::dvec3(scene.positions[scene.triangles[t][k]]);
}

// Unit geometric normal (by the winding); zero when the triangle has no area.
inline glm::dvec3 triangleNormal(const Scene& scene, std::uint32_t t) {
  const glm::dvec3 a = triangleCorner(scene, t, 0);
  const glm::dvec3 n = glm::cross(triangleCorner(scene, t, 1) - a, triangleCorner(scene, t, 2) - a);
  const double len = glm::length(n);
  return len > 0 ? n / len : glm::dvec3(0.0);
}

inline double triangleArea(const Scene& scene, std::uint32_t t) {
  const glm::dvec3 a = triangleCorner(scene, t, 0);
  return 0.5 *
         glm::length(glm::cross(triangleCorner(scene, t, 1) - a, triangleCorner(scene, t, 2) - a));
}

}  // namespace lightbake

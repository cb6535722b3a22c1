// The rule for triangles later stages leave out: zero area, or collinear up to float rounding.
// The loaders flag them (scene_load.cpp); cutAtContacts flags the pieces it makes by the same rule.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace lightbake {

// A triangle whose height is below this fraction of its reach (its longest edge or its corners'
// distance from the origin) is collinear up to float rounding: floats resolve about 6e-8 of a
// value, so this leaves room for the rounding of a transform and of UVs.
constexpr double kCollinearFraction = 1e-6;

// Collinear up to float rounding (twice the area is not zero): a height below what float
// positions (and float UVs) can resolve at this distance from the origin. Such a triangle covers
// no texel and has no normal worth the name.
inline bool collinearUpToRounding(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                                  double twiceArea) {
  const double longest =
      std::sqrt(std::max({glm::dot(b - a, b - a), glm::dot(c - a, c - a), glm::dot(c - b, c - b)}));
  const double reach = std::max({longest, glm::length(a), glm::length(b), glm::length(c)});
  return twiceArea / longest <= kCollinearFraction * reach;
}

// Zero area or collinear up to rounding.
inline bool degenerateTriangle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const double twiceArea = glm::length(glm::cross(b - a, c - a));
  return twiceArea == 0.0 || collinearUpToRounding(a, b, c, twiceArea);
}

}  // namespace lightbake

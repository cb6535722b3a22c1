// Least squares conformal maps (Levy, Petitjean, Ray, Maillot 2002).
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace lightbake {

// Parameterizes a triangle mesh given as `positions` (one per chart vertex) and `triangles`
// (indices into them). Returns one UV per vertex, scaled so that the UV area equals the 3D area
// and oriented so that triangles keep their winding. Returns an empty vector when the system
// cannot be solved (fewer than two distinct vertices).
std::vector<glm::dvec2> lscm(const std::vector<glm::dvec3>& positions,
                             const std::vector<glm::uvec3>& triangles);

}  // namespace lightbake

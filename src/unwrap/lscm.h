// Least squares conformal maps (Levy, Petitjean, Ray, Maillot 2002).
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace lightbake {

// Parameterizes a triangle mesh given as `positions` (one per chart vertex) and `triangles`
// (indices into them). Returns one UV per vertex, scaled so that the UV area equals the 3D area
// and oriented so that triangles keep their winding. The mesh must be one piece joined through
// edges: two pins fix the map, and a part they do not reach (another piece, a bow-tie's far
// side, a sliver with corners of its own, an unused vertex) is free, so the system is
// singular. Returns an empty vector when the system cannot be solved (that, or fewer than two
// distinct vertices).
std::vector<glm::dvec2> lscm(const std::vector<glm::dvec3>& positions,
                             const std::vector<glm::uvec3>& triangles);

// LSCM with vertices held: vertices [0, freeCount) of `positions` are solved for, every other
// vertex v stays at held[v - freeCount] (UVs in any unit: the solution comes in the same one,
// neither scaled nor turned). `triangles` need only be those touching a free vertex. Returns
// the free vertices' UVs, or an empty vector when the system cannot be solved (too few held
// vertices to fix the map).
std::vector<glm::dvec2> lscmHeld(const std::vector<glm::dvec3>& positions,
                                 const std::vector<glm::uvec3>& triangles, std::size_t freeCount,
                                 const std::vector<glm::dvec2>& held);

}  // namespace lightbake

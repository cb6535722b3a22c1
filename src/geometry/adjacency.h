// Triangle adjacency over welded positions, per primitive instance.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <lightbake/scene.h>

namespace lightbake {

struct Adjacency {
  // Per Scene triangle, per edge e (corners e -> e+1): the triangle across it, or -1 on a border,
  // at a non-manifold edge, or where the other side belongs to another instance.
  std::vector<std::array<std::int32_t, 3>> neighbour;
  // Per Scene vertex: a representative ID shared by vertices at the same position (within a
  // tolerance scaled to the instance's size) of the same instance.
  std::vector<std::uint32_t> weldedVertex;
};

// Degenerate triangles get no neighbours and are nobody's neighbour.
Adjacency buildAdjacency(const Scene& scene);

}  // namespace lightbake

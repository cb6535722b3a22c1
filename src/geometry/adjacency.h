// Triangle adjacency over welded positions, per primitive instance: which triangle lies across
// each edge. Unwrap grows charts over it, pack measures chart borders with it, post finds the seams
// it stitches along it.
//
// Contract: buildAdjacency reads the scene's positions (metres), triangles, instances, surface IDs
// and degenerate flags; it allocates and returns the result, never throws, and is deterministic
// (the result depends only on the scene).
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

// A vertex within 1e-6 of its instance's bounding-box diagonal (at least 1e-9 m) of an earlier
// vertex of the instance takes that vertex's ID (the first found, in a fixed order), else keeps
// its own. Two
// triangles are neighbours across an edge when they are the only two to use it (by welded
// vertices) and neither marks it as a contact edge (Scene::triangleContactEdges); where more meet
// (coincident duplicate faces, fins), two that are the only two of one surface
// (Scene::triangleSurface) still pair up. Degenerate triangles get no neighbours and are nobody's
// neighbour.
Adjacency buildAdjacency(const Scene& scene);

}  // namespace lightbake

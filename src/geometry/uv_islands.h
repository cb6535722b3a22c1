// UV islands: the triangles of a scene grouped where they meet at one position with one UV.
//
// An island is what an atlas calls a chart. Files duplicate a vertex where two islands meet (one
// position, two UVs) and often for other attributes too (a normal crease), so islands are found
// from the values of positions and UVs, not from vertex indices: this finds the charts of an
// exported light map back, and those of an engine's own unwrap.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

namespace lightbake {

// What two triangles must have in common to lie on one island.
enum class IslandLink {
  Corner,  // a corner: the same position with the same UV
  Edge,    // an edge: both of its ends, each the same position with the same UV
};

// The island of every triangle of `scene` (scene.triangleCount() entries), numbered densely from 0
// in the order of each island's first triangle; `count`, when given, gets the number of islands.
//
// `uvs` holds one UV per scene vertex (scene.vertexCount() entries; any UV set, in any unit).
// Triangles join only within one primitive instance (scene.triangleInstance). Positions and UVs
// compare bit for bit, except that -0 and +0 are one value. A degenerate triangle
// (scene.triangleDegenerate) joins nothing and is an island of its own. The numbering depends only
// on the scene, never on hashing or the order of joins.
std::vector<std::uint32_t> uvIslands(const Scene& scene, const std::vector<glm::vec2>& uvs,
                                     IslandLink link, std::uint32_t* count = nullptr);

}  // namespace lightbake

// The convex hull of a set of 2D points: what the packer turns charts by (their minimum-area
// bounding rectangle touches the hull along an edge), and what any stage needing a chart's
// outline can share.
//
// Contract: convexHull(points) returns the hull's vertices counter-clockwise (in a y-up frame),
// starting at the lowest-x point (lowest y among ties), each vertex once. Points on a hull edge
// between two vertices are not vertices (collinear points are dropped). Duplicates are ignored.
// With fewer than three distinct points the distinct points are returned in (x, y) order; when
// all points are collinear the result is the two ends of the segment. Exact in double: no
// tolerance, so nearly collinear points may or may not stay. Nothing throws.
#pragma once

#include <vector>

#include <glm/glm.hpp>

namespace lightbake {

std::vector<glm::dvec2> convexHull(std::vector<glm::dvec2> points);

}  // namespace lightbake

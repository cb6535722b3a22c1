// Chart preparation: each chart turned to its minimum-area bounding rectangle, moved to whole
// texels just above the origin, cut into pieces that fit a page, and rasterized into the
// footprint the packer places.
#pragma once

#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/unwrap.h>

#include "pack/bitmap.h"

namespace lightbake::packing {

// Appends to `out` the pieces of `chart`, each oriented and small enough for a page of `limit`
// texels a side. A chart is halved along its longer side (triangles go by their centroid) until
// every piece fits; a piece that cannot be cut further (one huge triangle) is scaled down to
// fit, with a warning appended to `warnings`. `eps` is the footprints' coverage tolerance, in
// texels (see geometry/coverage.h).
void splitToFit(Chart chart, int limit, double eps, std::vector<Chart>& out,
                std::vector<std::string>& warnings);

// The chart's size in whole texels (each side at least 1), counting overlaps down to `eps`.
glm::ivec2 extentOf(const Chart& chart, double eps);

// The texels the chart covers, as the final UVs will (conservative coverage down to `eps`).
Bitmap footprintOf(const Chart& chart, double eps);

}  // namespace lightbake::packing

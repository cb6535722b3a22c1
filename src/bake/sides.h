// Which side of a double-sided surface the bake lights. A light map holds one value per texel,
// which an engine shows on both sides of a double-sided material; scenes are often published with
// walls whose normals face out of the room and a double-sided material (the source renderer
// lights whichever side it sees), and lit from the front those walls see empty space and bake
// black. So each double-sided chart is baked for the side the scene encloses.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/bake.h>
#include <lightbake/pack.h>
#include <lightbake/raster.h>

#include "trace/ray_tracer.h"

namespace lightbake {

// Per chart of `atlas`: 1 where its material is double-sided and, with DoubleSided::Auto, the
// back of its surface looks onto clearly more of the scene than its front: from up to 32 of its
// texels, 8 fixed cosine-distributed directions on each side, a ray that meets any face counts;
// the back wins when it has at least a quarter of the rays more (so a partition with the room on
// both sides, or a plane in the open, stays lit from the front). 0 elsewhere, and everywhere
// with DoubleSided::Front. Deterministic: fixed directions, each chart decided on its own.
std::vector<std::uint8_t> chooseBackCharts(const Scene& scene, const Atlas& atlas,
                                           const RayTracer& tracer,
                                           const std::vector<TexelSamples>& pages,
                                           DoubleSided mode);

// Turns the normals (shading and geometric, centre and sub-samples) of every texel of the charts
// marked in `back` around, so that the bake lights their back side.
void turnToBack(const Atlas& atlas, const std::vector<std::uint8_t>& back,
                std::vector<TexelSamples>& pages);

}  // namespace lightbake

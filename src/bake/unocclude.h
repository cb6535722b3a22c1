// Moving texel samples out of geometry before they are integrated.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/pack.h>
#include <lightbake/raster.h>

#include "trace/ray_tracer.h"

namespace lightbake {

// For every covered texel, casts short rays from its sample along the surface, in the directions
// of the texel's own UV axes and their diagonals, as far as the texel's bilinear footprint
// reaches (one texel along an axis, sqrt 2 along a diagonal). When one of them hits the back of a
// single-sided face first, the sample is inside or behind that face: it moves to just past the
// nearest such face, projected back onto the plane of its own triangle (Godot's LightmapGI and
// Bakery do the same and call it "unocclude"). Sub-samples (supersampling) are treated the same
// way, each on its own. Returns the number of texels with any sample moved.
// Deterministic: each texel is decided on its own.
std::uint64_t unoccludeTexels(const Scene& scene, const Atlas& atlas, const RayTracer& tracer,
                              std::vector<TexelSamples>& pages);

}  // namespace lightbake

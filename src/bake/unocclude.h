// Moving texel samples out of geometry before they are integrated.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/bake.h>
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

// For every covered texel of each page whose first rays saw back faces (backfaceFraction > 0):
// 1 where its sample lies in an open gap rather than inside geometry, so that those back faces
// are across open space and the texel's dark value is right. Casts 8 rays from the sample along
// its surface (the texel's UV axes and diagonals, at the bake's origin offset), unbounded; the
// sample is in the open when at least half of them leave through no back face: they miss, or
// first meet a front face or a double-sided one. A sample inside a wall or a box (a floor
// running under it) meets the volume's inner faces in nearly every direction; one in the gap
// under a panel hung 2 cm below a ceiling runs out between the two in every direction.
// Deterministic: each texel is decided on its own.
void markOpenTexels(const Scene& scene, const Atlas& atlas, const RayTracer& tracer,
                    const std::vector<TexelSamples>& samples, std::vector<LightmapPage>& pages);

}  // namespace lightbake

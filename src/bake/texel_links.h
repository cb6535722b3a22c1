// Which neighbouring texels see each other: what keeps a filter from carrying light through a
// wall that stands on a surface its chart runs under.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/pack.h>
#include <lightbake/raster.h>

#include "trace/ray_tracer.h"

namespace lightbake {

// Per texel of each page: bit 0 set when the texel to its right, bit 1 when the texel below,
// is covered by the same chart and the segment between the two samples (each lifted off its
// surface by the ray offset) meets no geometry. Deterministic: each texel is decided on its own.
std::vector<std::vector<std::uint8_t>> linkTexels(const Atlas& atlas, const RayTracer& tracer,
                                                  const std::vector<TexelSamples>& pages);

}  // namespace lightbake

// Benchmark hooks of the bake, not part of the public API: bench/bake_rays_bench.cpp replays the
// rays a bake traced in a bare Embree loop to measure what the bake costs on top of tracing.
#pragma once

#include <vector>

#include <lightbake/bake.h>

#include "trace/recorded_ray.h"

namespace lightbake {

// bake(scene, atlas, options) that also appends to `rays`, when not null, every ray its
// integration traces (the texel samples' unocclude and link rays before it are not), in no
// particular order.
BakeResult bakeRecordingRays(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                             std::vector<RecordedRay>* rays);

}  // namespace lightbake

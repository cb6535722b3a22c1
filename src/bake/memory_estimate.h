// The bake's own check of its memory (bake.h's bakeMemoryEstimate), on the atlas it is given.
#pragma once

#include <lightbake/bake.h>

namespace lightbake {

// Throws Error naming the scene's file, the pages and the texels when bakeMemoryEstimate for
// `atlas` (covered texels from its UVs' area), beside what the process holds already, is past
// options.memoryLimit.
void checkAtlasBakeFits(const Scene& scene, const Atlas& atlas, const BakeOptions& options);

}  // namespace lightbake

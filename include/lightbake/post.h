// Clean-up of baked light maps: the classic artifacts of raw texels removed before export.
//
// In order: texels whose sample lies inside geometry (they see back faces) or whose shading
// normal points behind their face are marked invalid and refilled from valid texels of their own
// chart (or, for a chart with none, of the charts touching it); sampled (noisy) light is denoised
// by an edge-aware filter that never crosses charts or normal creases; texels on both sides of a
// seam between charts are made to agree under bilinear lookups; padding texels are dilated
// from the nearest valid texels of the chart beside them.
//
// Contract: cleanLightmaps takes the scene, atlas and bake result that belong together and
// changes the result's pages in place (values stay E/pi, linear, per texel); it allocates nothing
// the caller keeps beyond the stats.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <lightbake/bake.h>

namespace lightbake {

struct PostOptions {
  // A texel is inside geometry when more than this fraction of its first-vertex rays hit the
  // back of a single-sided face (Unity's default: 90% must see front faces).
  float backfaceTolerance = 0.1f;
  bool denoise = true;      // edge-aware filter on the sampled light (exact lights stay sharp)
  bool stitchSeams = true;  // continuous light across chart seams
  bool dilate = true;       // fill padding texels from their chart
  // Called on the calling thread as each step begins ("validity", "denoise", "refill",
  // "stitch", "dilate"), for a caller's progress display.
  std::function<void(const char* step)> progress;
};

struct PostStats {
  std::uint64_t invalidTexels = 0;   // covered texels judged inside geometry
  std::uint64_t refilledTexels = 0;  // invalid texels given a value from valid neighbours
  // Invalid texels of charts with no valid texel at all, given the value of the nearest valid
  // texel of a chart touching theirs (sharing a vertex, not folded back onto it).
  std::uint64_t borrowedTexels = 0;
  std::uint64_t dilatedTexels = 0;  // padding texels given a value
  // Seam steps: the largest and mean relative difference between bilinear lookups on the two
  // sides of chart seams, sampled along the shared edges, before and after stitching.
  std::size_t seamEdges = 0;
  double seamStepMaxBefore = 0.0, seamStepMeanBefore = 0.0;
  double seamStepMaxAfter = 0.0, seamStepMeanAfter = 0.0;
};

// Cleans every page of `baked` in place (irradianceOverPi, sampledOverPi and
// ambientOcclusion). Deterministic, whatever the thread count.
PostStats cleanLightmaps(const Scene& scene, const Atlas& atlas, BakeResult& baked,
                         const PostOptions& options = {});

}  // namespace lightbake

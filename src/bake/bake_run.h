// The bake's driver with what farms need (farm.h): the texels of one shard only, sums carried
// on from a checkpoint, a checkpoint after each pass, or no integration at all, every texel's
// sums taken from the parts of a sharded bake. bake() is runBake with none of them.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/bake.h>
#include <lightbake/farm.h>

#include "trace/recorded_ray.h"

namespace lightbake {

struct BakeRun {
  Shard shard;  // the texels baked; {0, 1}: all
  // What sums files of this run say they belong to (hashes, version, job): farm.cpp fills it and
  // has checked `resume` and `parts` against it.
  const BakeSums* identity = nullptr;
  const BakeSums* resume = nullptr;                // go on from these sums (this shard's)
  const std::vector<BakeSums>* parts = nullptr;    // merge: every shard's complete sums
  const CheckpointFunction* checkpoint = nullptr;  // after each pass
  // A shard's run: its sums come back here and no pages are made (BakeResult::pages empty).
  BakeSums* sums = nullptr;
};

BakeResult runBake(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                   const BakeRun& run, std::vector<RecordedRay>* rays);

// Per page, per tile (row * tiles across + column), the shard that bakes it; -1 for a tile
// without a covered texel (assignShardTiles, farm.cpp).
std::vector<std::vector<std::int32_t>> shardOfTiles(const std::vector<TexelSamples>& samples,
                                                    int count);

// The tile of texel `index` on a page `width` texels wide.
inline std::uint32_t tileOfTexel(std::uint32_t index, int width) {
  const auto w = static_cast<std::uint32_t>(width);
  const std::uint32_t across = (w + kShardTile - 1) / kShardTile;
  return (index / w) / kShardTile * across + (index % w) / kShardTile;
}

}  // namespace lightbake

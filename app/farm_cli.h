// The command line's side of bake farms (farm.h): `bake --shard I/N` writing its part file,
// `bake --checkpoint DIR` / `--resume DIR`, and `lightbake merge`. What identifies a bake to the
// library beyond its options is the bytes of the scene's input files and the bake's flags (less
// those each process sets for itself); the flags are stored in every sums file, so that `merge`
// finishes the bake exactly as `bake` would have.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <lightbake/lightbake.h>

#include "commands.h"

namespace lightbake::cli {

// Whether the bake is a farm's: a shard, checkpointed or resumed.
bool isFarmBake(const BakeArgs& a);
Shard shardOf(const BakeArgs& a);  // {0, 1} without --shard

// What the sums files of this bake say they belong to (FarmJob), from its flags and the bytes
// of the scene's input files.
FarmJob farmJob(const BakeArgs& a, const Scene& scene);

// A shard's bake (a.shard), checkpointed and resumed as asked: writes
// <output>/shard-I-of-N.lbpart. Returns what it wrote.
std::filesystem::path bakeShardToFile(const BakeArgs& a, const Scene& scene, const Atlas& atlas,
                                      const BakeOptions& options);

// A whole bake with --checkpoint and/or --resume.
BakeResult bakeCheckpointed(const BakeArgs& a, const Scene& scene, const Atlas& atlas,
                            const BakeOptions& options);

// `lightbake merge`: reads the parts, checks them, finishes the bake their flags describe
// (parsed by `parseBakeFlags`, which throws Error naming the file for flags that do not parse)
// into a.outputDir through runBake.
using BakeFlagParser =
    std::function<BakeArgs(const std::vector<std::string>& flags, const std::string& file)>;
int runMerge(const MergeArgs& a, const BakeFlagParser& parseBakeFlags);

}  // namespace lightbake::cli

// Bake farms: a bake split into shards that separate processes (machines) bake, merged into the
// bytes one process would have made; and checkpoints of a bake's running sums, to resume a bake
// that was stopped or to add samples to a finished one.
//
// Why the bytes are the same: every texel's paths draw from random streams of its own, seeded by
// (seed, texel, sample) (bake.h), and a texel's sums are added up in sample order whoever traces
// them. A shard takes the covered texels of its tiles only; the merge puts each texel's sums back
// in its place and finishes the bake (per-texel means, open texels) as bake() does. Every other
// step (texel samples, unocclude, texel links) is deterministic and done again where needed.
//
// Which texels a shard bakes: the pages are cut into tiles of kShardTile x kShardTile texels;
// the tiles with covered texels, taken in a fixed scrambled order (so that neighbouring tiles,
// a bright corner of a room, go to different shards), each go to the shard with the fewest
// covered texels so far (ties: the lower index). Shards then differ by one tile's texels at most.
//
// The sums file (encodeBakeSums; docs/ALGORITHMS.md "Bake farms" gives the byte layout): a
// header (magic, format version, lightbake version, hashes of the scene, options and atlas,
// shard, samples, tile list), the per-texel columns, and an FNV-1a 64 checksum of everything
// before it. The same file is a shard's part and a bake's checkpoint.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <lightbake/bake.h>

namespace lightbake {

constexpr int kShardTile = 8;  // texels along a tile's side

// Shard `index` of `count` (0 <= index < count); {0, 1} is the whole bake.
struct Shard {
  int index = 0, count = 1;
};

// What identifies a bake beyond what the library sees: hashes the caller adds (the CLI: the
// bytes of the scene's input files; its flags), and a description it stores in the sums file
// (the CLI: its flags, so that `lightbake merge` can finish the bake).
struct FarmJob {
  std::uint64_t inputHash = 0;     // mixed into BakeSums::sceneHash
  std::uint64_t settingsHash = 0;  // mixed into BakeSums::optionsHash
  std::string description;         // BakeSums::job
};

// The raw (not yet cleaned) sums of a shard's texels after `samplesDone` samples each.
struct BakeSums {
  std::string version;  // lightbake's (kVersion) that made it
  // What the sums belong to: scene (geometry + FarmJob::inputHash), options that shape the sums
  // (all but samples, pass size, time budget, threads and memory; + FarmJob::settingsHash),
  // atlas (pages and light-map UVs).
  std::uint64_t sceneHash = 0, optionsHash = 0, atlasHash = 0;
  Shard shard;
  int samplesDone = 0;    // paths per texel in the sums
  int samplesWanted = 0;  // the bake's samplesPerTexel (ambient occlusion cast as many rays)
  std::string job;        // FarmJob::description
  // The shard's tiles: page, then tile index (row * tiles across + column), in ascending order.
  std::vector<std::uint32_t> tilePages, tiles;
  // Per texel of the shard, in the bake's order (page by page, row-major):
  std::vector<glm::vec3> exact;         // lights without a size; empty when the scene has none
  std::vector<float> ambientOcclusion;  // empty unless BakeOptions::aoDistance
  std::vector<glm::vec3> direct, indirect;
  std::vector<std::uint32_t> backfaceHits, firstRays;
  // Rays traced for these texels: the exact part and ambient occlusion's; the paths'.
  std::uint64_t exactShadowRays = 0, pathShadowRays = 0, pathRays = 0;
  std::string source;  // the file it was read from (messages); not stored

  std::size_t texels() const { return direct.size(); }
  bool complete() const { return samplesDone == samplesWanted; }
};

// Called after each pass with the sums so far (a checkpoint's content).
using CheckpointFunction = std::function<void(const BakeSums&)>;

// Which tiles go to which of `count` shards (see above), for the atlas's texel samples
// (rasterizeTexels): per shard, its tiles as BakeSums::tilePages / tiles. Throws OptionsError
// (naming Shard::count) for a count under 1 or over 65536.
struct ShardTiles {
  std::vector<std::uint32_t> pages, tiles;
};
std::vector<ShardTiles> assignShardTiles(const std::vector<TexelSamples>& samples, int count);

// Bakes shard `shard` of the bake `bake(scene, atlas, options)` makes: the sums of its texels,
// complete (options.samples per texel). With `resume` (a checkpoint of this shard of this bake,
// at most as many samples), it goes on from there. `checkpoint`, when given, is called after
// each pass. Throws OptionsError for a bad shard or a time budget (shards must agree on their
// samples), Error when `resume` is not of this bake (naming resume->source and what differs).
BakeSums bakeShard(const Scene& scene, const Atlas& atlas, const BakeOptions& options, Shard shard,
                   const FarmJob& job = {}, const BakeSums* resume = nullptr,
                   const CheckpointFunction& checkpoint = {});

// bake() with checkpoints: as bake(scene, atlas, options), going on from `resume` (a checkpoint
// of the whole bake, shard 0 of 1) when given, calling `checkpoint` after each pass. The result
// is the same bytes as bake()'s, however often it was stopped and resumed, and when the
// checkpoint had fewer samples than options.samples (more samples onto a finished bake).
BakeResult bakeWithCheckpoints(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                               const FarmJob& job = {}, const BakeSums* resume = nullptr,
                               const CheckpointFunction& checkpoint = {});

// The result bake(scene, atlas, options) gives, from the complete sums of every shard of it (in
// any order). Throws Error, naming the files (BakeSums::source), when a part is of another bake
// (scene, options, atlas or lightbake version), incomplete, of another shard count, or when a
// shard is missing or given twice.
BakeResult mergeShards(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                       const std::vector<BakeSums>& parts, const FarmJob& job = {});

// Checks that the parts belong together (as mergeShards, without a scene): the same hashes,
// version and shard count, complete, each shard once. Throws Error naming the files.
void checkShardSet(const std::vector<BakeSums>& parts);

// The sums file's bytes, and back. decodeBakeSums throws Error naming `file` for anything that
// is not a whole sums file of this format version: another file, a truncated one, a changed byte
// (checksum), counts that do not fit.
std::vector<std::uint8_t> encodeBakeSums(const BakeSums& sums);
BakeSums decodeBakeSums(const std::vector<std::uint8_t>& bytes, const std::string& file);
BakeSums readBakeSums(const std::filesystem::path& file);

// FNV-1a 64 of `size` bytes, continuing from `hash` (the offset basis to start).
constexpr std::uint64_t kFnvOffsetBasis = 0xcbf29ce484222325ull;
std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t hash = kFnvOffsetBasis);

}  // namespace lightbake

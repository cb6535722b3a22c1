// Bake farms (farm.h): the shards' tiles, the sums file, and the checks that parts and
// checkpoints belong to the bake they are used for. The bake itself is bake.cpp's runBake.
#include <lightbake/farm.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <map>
#include <queue>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <lightbake/error.h>
#include <lightbake/version.h>

#include "bake/bake_run.h"
#include "core/check.h"
#include "core/file_util.h"
#include "core/random.h"

namespace lightbake {

namespace {

// The most shards a bake may be cut into.
constexpr int kMaxShards = 65536;
// Mixed into a tile's number to scramble the order tiles are dealt out in.
constexpr std::uint64_t kTileOrderSalt = 0x7113D0Bull;

// The sums file: its first 8 bytes, and the layout's version (docs/ALGORITHMS.md).
constexpr char kMagic[8] = {'L', 'B', 'S', 'U', 'M', 'S', '\r', '\n'};
constexpr std::uint32_t kFormatVersion = 1;
constexpr std::uint32_t kHasExact = 1, kHasAmbientOcclusion = 2;

std::uint64_t hashMore(std::uint64_t hash, std::uint64_t value) {
  return fnv1a64(&value, sizeof value, hash);
}

template <class T>
std::uint64_t hashVector(std::uint64_t hash, const std::vector<T>& v) {
  hash = hashMore(hash, v.size());
  return v.empty() ? hash : fnv1a64(v.data(), v.size() * sizeof(T), hash);
}

std::uint64_t hashFloat(std::uint64_t hash, float value) {
  return fnv1a64(&value, sizeof value, hash);
}

std::uint64_t hashVec3(std::uint64_t hash, const glm::vec3& v) {
  for (int c = 0; c < 3; ++c) hash = hashFloat(hash, v[c]);
  return hash;
}

// What light transport reads of the scene: geometry, materials' light factors, lights.
std::uint64_t sceneHash(const Scene& scene, std::uint64_t inputHash) {
  std::uint64_t h = hashMore(kFnvOffsetBasis, inputHash);
  h = hashVector(h, scene.positions);
  h = hashVector(h, scene.normals);
  h = hashVector(h, scene.texcoords0);
  h = hashVector(h, scene.triangles);
  h = hashVector(h, scene.triangleMaterial);
  h = hashVector(h, scene.triangleDegenerate);
  for (const Material& m : scene.materials) {
    for (int c = 0; c < 4; ++c) h = hashFloat(h, m.baseColorFactor[c]);
    h = hashVec3(h, m.emission());
    h = hashMore(h, static_cast<std::uint64_t>(m.alphaMode) << 1 | (m.doubleSided ? 1 : 0));
    h = hashFloat(h, m.alphaCutoff);
    h = hashMore(h, static_cast<std::uint64_t>(m.baseColorTexture.image + 1) << 32 |
                        static_cast<std::uint32_t>(m.emissiveTexture.image + 1));
  }
  for (const Light& l : scene.lights) {
    h = hashMore(h, static_cast<std::uint64_t>(l.type));
    h = hashVec3(h, l.color * l.intensity);
    h = hashVec3(h, l.position);
    h = hashVec3(h, l.direction);
    for (float f : {l.rangeMetres, l.innerConeAngle, l.outerConeAngle, l.radiusMetres,
                    l.angularDiameterRadians})
      h = hashFloat(h, f);
  }
  return h;
}

// The options that shape the sums: all but the samples, the pass size, the time budget, the
// threads, the memory limit and the callbacks.
std::uint64_t optionsHash(const BakeOptions& o, std::uint64_t settingsHash) {
  std::uint64_t h = hashMore(kFnvOffsetBasis, settingsHash);
  h = fnv1a64(kVersion, std::strlen(kVersion), h);
  h = hashMore(h, static_cast<std::uint64_t>(o.bounces + 1));
  h = hashMore(h, static_cast<std::uint64_t>(o.doubleSided));
  h = hashVec3(h, o.skyRadiance);
  if (o.skyMap) {
    h = hashMore(h, static_cast<std::uint64_t>(o.skyMap->width) << 32 |
                        static_cast<std::uint32_t>(o.skyMap->height));
    h = hashVector(h, o.skyMap->radiance);
  }
  for (float f : {o.skyMapScale, o.lightRadiusOverride, o.sunAngleOverrideDegrees, o.aoDistance})
    h = hashFloat(h, f);
  h = hashMore(h, static_cast<std::uint64_t>(o.supersample));
  h = hashMore(h, o.seed);
  return hashMore(h, o.unocclude ? 1 : 0);
}

std::uint64_t atlasHash(const Atlas& atlas) {
  std::uint64_t h = kFnvOffsetBasis;
  for (const PageSize& p : atlas.pages)
    h = hashMore(h,
                 static_cast<std::uint64_t>(p.width) << 32 | static_cast<std::uint32_t>(p.height));
  h = hashVector(h, atlas.uvs.cornerUVs);
  return hashVector(h, atlas.uvs.trianglePage);
}

// What sums files of this bake say they belong to.
BakeSums identityOf(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                    const FarmJob& job) {
  BakeSums s;
  s.version = kVersion;
  s.sceneHash = sceneHash(scene, job.inputHash);
  s.optionsHash = optionsHash(options, job.settingsHash);
  s.atlasHash = atlasHash(atlas);
  s.job = job.description;
  return s;
}

// Throws Error naming `sums` (and `other`, the file it is compared with, when not empty) when
// it is not of the bake `expected` identifies.
void checkSameBake(const BakeSums& sums, const BakeSums& expected, const std::string& other) {
  const std::string against = other.empty() ? "this bake" : other;
  if (sums.version != expected.version)
    throw Error(fmt::format("{}: made by lightbake {}, {} by {}: its sums are not comparable",
                            sums.source, sums.version, against, expected.version));
  auto differs = [&](const char* what) {
    return Error(fmt::format("{}: not of the same bake as {}: {}", sums.source, against, what));
  };
  if (sums.sceneHash != expected.sceneHash)
    throw differs("the scene differs (its files' bytes or geometry)");
  if (sums.optionsHash != expected.optionsHash)
    throw differs("the options differ (flags other than --samples, --time-budget, --threads)");
  if (sums.atlasHash != expected.atlasHash) throw differs("the atlas differs (pages or UVs)");
}

void checkShard(const Shard& shard) {
  if (shard.count < 1 || shard.count > kMaxShards)
    throw OptionsError("Shard::count", fmt::format("Shard::count is {}; it must be from 1 to {}",
                                                   shard.count, kMaxShards));
  if (shard.index < 0 || shard.index >= shard.count)
    throw OptionsError("Shard::index", fmt::format("Shard::index is {}; it must be from 0 to {}",
                                                   shard.index, shard.count - 1));
}

// A checkpoint to go on from: this shard of this bake, no more samples than asked.
void checkResume(const BakeSums& resume, const BakeSums& identity, const Shard& shard,
                 int samples) {
  checkSameBake(resume, identity, "");
  if (resume.shard.index != shard.index || resume.shard.count != shard.count)
    throw Error(fmt::format("{}: a checkpoint of shard {} of {}; this run bakes shard {} of {}",
                            resume.source, resume.shard.index, resume.shard.count, shard.index,
                            shard.count));
  if (resume.samplesDone > samples)
    throw Error(
        fmt::format("{}: holds {} samples per texel, more than the {} of "
                    "BakeOptions::samples: ask for {} or more",
                    resume.source, resume.samplesDone, samples, resume.samplesDone));
}

// Appends little-endian values to a byte vector.
class Writer {
 public:
  explicit Writer(std::size_t reserve) { bytes_.reserve(reserve); }
  void raw(const void* data, std::size_t size) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    bytes_.insert(bytes_.end(), p, p + size);
  }
  void u32(std::uint32_t v) { raw(&v, sizeof v); }
  void u64(std::uint64_t v) { raw(&v, sizeof v); }
  void text(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  template <class T>
  void column(const std::vector<T>& v) {
    if (!v.empty()) raw(v.data(), v.size() * sizeof(T));
  }
  std::vector<std::uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

// Reads what Writer wrote, every read checked against the end.
class Reader {
 public:
  Reader(const std::vector<std::uint8_t>& bytes, std::size_t end, const std::string& file)
      : bytes_(bytes), end_(end), file_(file) {}
  void raw(void* data, std::size_t size) {
    need(size);
    if (size > 0) std::memcpy(data, bytes_.data() + at_, size);
    at_ += size;
  }
  std::uint32_t u32() {
    std::uint32_t v;
    raw(&v, sizeof v);
    return v;
  }
  std::uint64_t u64() {
    std::uint64_t v;
    raw(&v, sizeof v);
    return v;
  }
  std::string text(std::size_t most) {
    const std::uint32_t size = u32();
    if (size > most) throw Error(fmt::format("{}: a text of {} bytes in the header", file_, size));
    std::string s(size, '\0');
    raw(s.data(), size);
    return s;
  }
  template <class T>
  void column(std::vector<T>& v, std::uint64_t count) {
    need(count * sizeof(T));
    v.resize(count);
    raw(v.data(), count * sizeof(T));
  }
  void need(std::uint64_t size) const {
    if (size > end_ - at_)
      throw Error(fmt::format("{}: truncated: {} bytes, too few for what its header lists", file_,
                              bytes_.size()));
  }
  std::size_t at() const { return at_; }

 private:
  const std::vector<std::uint8_t>& bytes_;
  std::size_t end_, at_ = 0;
  const std::string& file_;
};

}  // namespace

std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t hash) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  for (std::size_t k = 0; k < size; ++k) hash = (hash ^ p[k]) * 0x100000001b3ull;
  return hash;
}

std::vector<std::vector<std::int32_t>> shardOfTiles(const std::vector<TexelSamples>& samples,
                                                    int count) {
  checkShard(Shard{0, count});
  struct Tile {
    std::uint64_t order;
    std::uint32_t page, tile, texels;
  };
  std::vector<Tile> tiles;
  std::vector<std::vector<std::int32_t>> owners(samples.size());
  std::uint64_t number = 0;
  for (std::uint32_t p = 0; p < samples.size(); ++p) {
    const TexelSamples& s = samples[p];
    const int across = (s.width + kShardTile - 1) / kShardTile;
    const int down = (s.height + kShardTile - 1) / kShardTile;
    std::vector<std::uint32_t> covered(static_cast<std::size_t>(across) * down, 0);
    for (std::uint32_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0) ++covered[tileOfTexel(i, s.width)];
    owners[p].assign(covered.size(), -1);
    for (std::uint32_t t = 0; t < covered.size(); ++t, ++number)
      if (covered[t] > 0) tiles.push_back({mix64(number ^ kTileOrderSalt), p, t, covered[t]});
  }
  // Dealt out in a scrambled order, each to the shard with the fewest texels so far
  std::sort(tiles.begin(), tiles.end(), [](const Tile& a, const Tile& b) {
    return a.order != b.order ? a.order < b.order
                              : std::make_pair(a.page, a.tile) < std::make_pair(b.page, b.tile);
  });
  using Load = std::pair<std::uint64_t, std::int32_t>;  // texels so far, shard
  std::priority_queue<Load, std::vector<Load>, std::greater<Load>> least;
  for (std::int32_t i = 0; i < count; ++i) least.push({0, i});
  for (const Tile& t : tiles) {
    const Load l = least.top();
    least.pop();
    owners[t.page][t.tile] = l.second;
    least.push({l.first + t.texels, l.second});
  }
  return owners;
}

std::vector<ShardTiles> assignShardTiles(const std::vector<TexelSamples>& samples, int count) {
  const std::vector<std::vector<std::int32_t>> owners = shardOfTiles(samples, count);
  std::vector<ShardTiles> shards(static_cast<std::size_t>(count));
  for (std::uint32_t p = 0; p < owners.size(); ++p)
    for (std::uint32_t t = 0; t < owners[p].size(); ++t)
      if (owners[p][t] >= 0) {
        shards[static_cast<std::size_t>(owners[p][t])].pages.push_back(p);
        shards[static_cast<std::size_t>(owners[p][t])].tiles.push_back(t);
      }
  return shards;
}

BakeSums bakeShard(const Scene& scene, const Atlas& atlas, const BakeOptions& options, Shard shard,
                   const FarmJob& job, const BakeSums* resume,
                   const CheckpointFunction& checkpoint) {
  checkShard(shard);
  if (shard.count > 1 && options.timeBudgetSeconds > 0)
    throw OptionsError("BakeOptions::timeBudgetSeconds",
                       "BakeOptions::timeBudgetSeconds cannot bound a shard: every shard of a "
                       "bake must take all its samples for the merge");
  const BakeSums identity = identityOf(scene, atlas, options, job);
  if (resume) checkResume(*resume, identity, shard, samplesPerTexel(options));
  BakeSums sums;
  BakeRun run;
  run.shard = shard;
  run.identity = &identity;
  run.resume = resume;
  run.checkpoint = &checkpoint;
  run.sums = &sums;
  runBake(scene, atlas, options, run, nullptr);
  return sums;
}

BakeResult bakeWithCheckpoints(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                               const FarmJob& job, const BakeSums* resume,
                               const CheckpointFunction& checkpoint) {
  const BakeSums identity = identityOf(scene, atlas, options, job);
  if (resume) checkResume(*resume, identity, Shard{}, samplesPerTexel(options));
  BakeRun run;
  run.identity = &identity;
  run.resume = resume;
  run.checkpoint = &checkpoint;
  return runBake(scene, atlas, options, run, nullptr);
}

void checkShardSet(const std::vector<BakeSums>& parts) {
  if (parts.empty()) throw Error("no parts to merge");
  const BakeSums& first = parts[0];
  for (const BakeSums& p : parts) {
    if (!p.complete())
      throw Error(
          fmt::format("{}: holds {} of {} samples per texel: an unfinished shard (a "
                      "checkpoint), not a part to merge",
                      p.source, p.samplesDone, p.samplesWanted));
    checkSameBake(p, first, first.source);
    if (p.shard.count != first.shard.count)
      throw Error(fmt::format("{}: shard {} of {}, but {} is shard {} of {}", p.source,
                              p.shard.index, p.shard.count, first.source, first.shard.index,
                              first.shard.count));
    if (p.samplesDone != first.samplesDone)
      throw Error(fmt::format("{}: {} samples per texel, {} has {}", p.source, p.samplesDone,
                              first.source, first.samplesDone));
  }
  std::map<int, const BakeSums*> byShard;
  for (const BakeSums& p : parts) {
    const auto [at, added] = byShard.emplace(p.shard.index, &p);
    if (!added)
      throw Error(fmt::format("shard {} of {} given twice: {} and {}", p.shard.index, p.shard.count,
                              at->second->source, p.source));
  }
  std::vector<int> missing;
  for (int i = 0; i < first.shard.count; ++i)
    if (!byShard.count(i)) missing.push_back(i);
  if (!missing.empty())
    throw Error(fmt::format("shard{} {} of {} missing ({} of {} parts given)",
                            missing.size() > 1 ? "s" : "", fmt::join(missing, ", "),
                            first.shard.count, parts.size(), first.shard.count));
}

BakeResult mergeShards(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                       const std::vector<BakeSums>& parts, const FarmJob& job) {
  checkShardSet(parts);
  const BakeSums identity = identityOf(scene, atlas, options, job);
  checkSameBake(parts[0], identity, "");
  if (parts[0].samplesWanted != samplesPerTexel(options))
    throw Error(fmt::format("{}: {} samples per texel, the merge's BakeOptions::samples asks {}",
                            parts[0].source, parts[0].samplesWanted, samplesPerTexel(options)));
  BakeRun run;
  run.identity = &identity;
  run.parts = &parts;
  return runBake(scene, atlas, options, run, nullptr);
}

// Long: the file's layout in one place, field after field, so that it reads as the format.
std::vector<std::uint8_t> encodeBakeSums(const BakeSums& s) {
  const std::uint64_t n = s.texels();
  LB_CHECK(s.indirect.size() == n && s.backfaceHits.size() == n && s.firstRays.size() == n &&
           (s.exact.empty() || s.exact.size() == n) &&
           (s.ambientOcclusion.empty() || s.ambientOcclusion.size() == n) &&
           s.tilePages.size() == s.tiles.size())
      << "sums columns of different lengths";
  Writer w(256 + s.job.size() + 8 * s.tiles.size() + 48 * n);
  w.raw(kMagic, sizeof kMagic);
  w.u32(kFormatVersion);
  w.text(s.version);
  w.u64(s.sceneHash);
  w.u64(s.optionsHash);
  w.u64(s.atlasHash);
  w.u32(static_cast<std::uint32_t>(s.shard.index));
  w.u32(static_cast<std::uint32_t>(s.shard.count));
  w.u32(static_cast<std::uint32_t>(s.samplesDone));
  w.u32(static_cast<std::uint32_t>(s.samplesWanted));
  w.u64(n);
  w.u64(s.tiles.size());
  w.u32((s.exact.empty() ? 0 : kHasExact) |
        (s.ambientOcclusion.empty() ? 0 : kHasAmbientOcclusion));
  w.u64(s.exactShadowRays);
  w.u64(s.pathShadowRays);
  w.u64(s.pathRays);
  w.text(s.job);
  w.column(s.tilePages);
  w.column(s.tiles);
  w.column(s.exact);
  w.column(s.ambientOcclusion);
  w.column(s.direct);
  w.column(s.indirect);
  w.column(s.backfaceHits);
  w.column(s.firstRays);
  w.u64(fnv1a64(w.bytes().data(), w.bytes().size()));
  return std::move(w.bytes());
}

// Long: the reader mirrors encodeBakeSums field by field, each checked.
BakeSums decodeBakeSums(const std::vector<std::uint8_t>& bytes, const std::string& file) {
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw Error(fmt::format("{}: not a lightbake sums file (part or checkpoint)", file));
  if (bytes.size() < sizeof kMagic + 4 + 8)
    throw Error(fmt::format("{}: truncated: {} bytes", file, bytes.size()));
  Reader r(bytes, bytes.size() - 8, file);
  char magic[sizeof kMagic];
  r.raw(magic, sizeof magic);
  const std::uint32_t format = r.u32();
  if (format != kFormatVersion)
    throw Error(fmt::format("{}: sums format version {}; this lightbake ({}) reads version {}",
                            file, format, kVersion, kFormatVersion));
  BakeSums s;
  s.source = file;
  s.version = r.text(64);
  s.sceneHash = r.u64();
  s.optionsHash = r.u64();
  s.atlasHash = r.u64();
  s.shard.index = static_cast<int>(r.u32());
  s.shard.count = static_cast<int>(r.u32());
  s.samplesDone = static_cast<int>(r.u32());
  s.samplesWanted = static_cast<int>(r.u32());
  const std::uint64_t n = r.u64(), tiles = r.u64();
  const std::uint32_t flags = r.u32();
  s.exactShadowRays = r.u64();
  s.pathShadowRays = r.u64();
  s.pathRays = r.u64();
  s.job = r.text(1u << 20);
  // Counts past the file's size are a truncated (or broken) file, found before any allocation.
  const std::uint64_t columns =
      3 * 4 * ((flags & kHasExact ? 1 : 0) + 2) + 4 * ((flags & kHasAmbientOcclusion ? 1 : 0) + 2);
  if (n > bytes.size() || tiles > bytes.size())
    throw Error(
        fmt::format("{}: truncated or corrupted: {} bytes, its header lists {} texels and "
                    "{} tiles",
                    file, bytes.size(), n, tiles));
  const std::uint64_t expected = r.at() + 8 * tiles + columns * n + 8;
  if (bytes.size() != expected)
    throw Error(fmt::format("{}: {}: {} bytes, its header makes it {}", file,
                            bytes.size() < expected ? "truncated" : "bytes past its end",
                            bytes.size(), expected));
  std::uint64_t stored;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (stored != fnv1a64(bytes.data(), bytes.size() - 8))
    throw Error(fmt::format("{}: checksum mismatch: the file was changed or corrupted", file));
  r.column(s.tilePages, tiles);
  r.column(s.tiles, tiles);
  if (flags & kHasExact) r.column(s.exact, n);
  if (flags & kHasAmbientOcclusion) r.column(s.ambientOcclusion, n);
  r.column(s.direct, n);
  r.column(s.indirect, n);
  r.column(s.backfaceHits, n);
  r.column(s.firstRays, n);
  if (s.shard.count < 1 || s.shard.index < 0 || s.shard.index >= s.shard.count ||
      s.samplesDone < 0 || s.samplesWanted < 1 || s.samplesDone > s.samplesWanted)
    throw Error(fmt::format("{}: shard {} of {} with {} of {} samples cannot be", file,
                            s.shard.index, s.shard.count, s.samplesDone, s.samplesWanted));
  return s;
}

BakeSums readBakeSums(const std::filesystem::path& file) {
  return decodeBakeSums(readFileBytes(file), file.string());
}

}  // namespace lightbake

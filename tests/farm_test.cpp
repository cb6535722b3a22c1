// Bake farms (farm.h): shards merged to the bytes of one bake, checkpoints resumed to the bytes
// of an uninterrupted bake (also with more samples than the checkpoint holds), and every kind of
// part that does not belong refused with the file named.
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <lightbake/error.h>
#include <lightbake/farm.h>

#include "bake_test_util.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

// A floor with a box on it, a point light with a size (sampled), one without (exact) and a
// sky: every column of the sums file is filled, with bounces between box and floor.
Scene farmScene() {
  GltfBuilder b;
  MeshData floor = gridPlane(4, 4, 1.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(2.0f, 0.0f, 2.0f);
  b.addNode({{"mesh", b.addMesh({floor})}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, glm::vec3(0.3f, 0.5f, 0.0f))})}});
  addLight(b,
           {{"type", "point"}, {"intensity", 40.0}, {"extras", {{"lightbake", {{"radius", 0.2}}}}}},
           {{"translation", {1.0, 2.0, 1.0}}});
  addLight(b, {{"type", "point"}, {"intensity", 10.0}}, {{"translation", {-1.0, 1.5, -1.0}}});
  return loadBuilt(b);
}

BakeOptions farmOptions() {
  BakeOptions o;
  o.samples = 8;
  o.bounces = 2;
  o.supersample = 2;
  o.aoDistance = 0.5f;
  o.skyRadiance = glm::vec3(0.1f, 0.2f, 0.3f);
  o.samplesPerPass = 4;
  return o;
}

template <class T>
bool sameBytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Every page of the two results the same bytes, and the same figures.
void expectSameResult(const BakeResult& want, const BakeResult& got) {
  ASSERT_EQ(want.pages.size(), got.pages.size());
  for (std::size_t p = 0; p < want.pages.size(); ++p) {
    const LightmapPage &a = want.pages[p], &b = got.pages[p];
    EXPECT_TRUE(sameBytes(a.irradianceOverPi, b.irradianceOverPi)) << "page " << p;
    EXPECT_TRUE(sameBytes(a.sampledOverPi, b.sampledOverPi)) << "page " << p;
    EXPECT_TRUE(sameBytes(a.backfaceFraction, b.backfaceFraction)) << "page " << p;
    EXPECT_TRUE(sameBytes(a.ambientOcclusion, b.ambientOcclusion)) << "page " << p;
    EXPECT_TRUE(sameBytes(a.covered, b.covered)) << "page " << p;
    EXPECT_TRUE(sameBytes(a.links, b.links)) << "page " << p;
    EXPECT_TRUE(sameBytes(a.open, b.open)) << "page " << p;
  }
  EXPECT_EQ(want.stats.texels, got.stats.texels);
  EXPECT_EQ(want.stats.samples, got.stats.samples);
  EXPECT_EQ(want.stats.shadowRays, got.stats.shadowRays);
  EXPECT_EQ(want.stats.pathRays, got.stats.pathRays);
  EXPECT_EQ(want.stats.unoccludedTexels, got.stats.unoccludedTexels);
  EXPECT_EQ(want.warnings, got.warnings);
}

// The shards of a bake, each through its file's bytes and back.
std::vector<BakeSums> bakeParts(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                                int count) {
  std::vector<BakeSums> parts;
  for (int i = 0; i < count; ++i) {
    const BakeSums sums = bakeShard(scene, atlas, options, Shard{i, count});
    parts.push_back(decodeBakeSums(encodeBakeSums(sums), "part" + std::to_string(i)));
  }
  return parts;
}

// The Error message of `f`, or "" when it throws none.
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

struct Fixture {
  Scene scene = farmScene();
  Atlas atlas = packAt(scene, 12.0f);
  BakeOptions options = farmOptions();
};

TEST(Farm, MergedShardsAreTheBytesOfOneBake) {
  Fixture f;
  const BakeResult single = bake(f.scene, f.atlas, f.options);
  ASSERT_GT(single.stats.texels, 300u);
  for (int count : {1, 2, 4, 7}) {
    SCOPED_TRACE("shards: " + std::to_string(count));
    std::vector<BakeSums> parts = bakeParts(f.scene, f.atlas, f.options, count);
    std::swap(parts.front(), parts.back());  // any order
    expectSameResult(single, mergeShards(f.scene, f.atlas, f.options, parts));
  }
}

TEST(Farm, TilesCoverEveryCoveredTexelOnceAndBalance) {
  Fixture f;
  const std::vector<TexelSamples> samples = rasterizeTexels(f.scene, f.atlas, 2);
  std::size_t covered = 0;
  for (const TexelSamples& s : samples)
    for (std::int32_t t : s.triangle) covered += t >= 0;
  const std::vector<ShardTiles> shards = assignShardTiles(samples, 7);
  ASSERT_EQ(shards.size(), 7u);
  std::vector<std::vector<int>> owners(samples.size());
  for (std::size_t p = 0; p < samples.size(); ++p)
    owners[p].assign(
        static_cast<std::size_t>(((samples[p].width + 7) / 8) * ((samples[p].height + 7) / 8)), 0);
  std::vector<std::size_t> texels(7, 0);
  for (std::size_t i = 0; i < shards.size(); ++i)
    for (std::size_t k = 0; k < shards[i].tiles.size(); ++k) {
      const std::uint32_t p = shards[i].pages[k], t = shards[i].tiles[k];
      ++owners[p][t];
      const TexelSamples& s = samples[p];
      const int across = (s.width + 7) / 8;
      const int x0 = static_cast<int>(t % across) * 8, y0 = static_cast<int>(t / across) * 8;
      for (int y = y0; y < std::min(y0 + 8, s.height); ++y)
        for (int x = x0; x < std::min(x0 + 8, s.width); ++x)
          texels[i] += s.triangle[static_cast<std::size_t>(y) * s.width + x] >= 0;
    }
  std::size_t total = 0;
  for (std::size_t t : texels) total += t;
  EXPECT_EQ(total, covered);
  for (const auto& page : owners)
    for (int n : page) EXPECT_LE(n, 1);  // no tile twice
  const auto [least, most] = std::minmax_element(texels.begin(), texels.end());
  EXPECT_LE(*most - *least, 64u) << "shards differ by more than a tile";
}

TEST(Farm, ResumedCheckpointsAreTheBytesOfAnUninterruptedBake) {
  Fixture f;
  const BakeResult single = bake(f.scene, f.atlas, f.options);
  // Checkpoints after every pass (4 samples each); resume from the first
  std::vector<std::vector<std::uint8_t>> checkpoints;
  const BakeResult checkpointed =
      bakeWithCheckpoints(f.scene, f.atlas, f.options, {}, nullptr,
                          [&](const BakeSums& s) { checkpoints.push_back(encodeBakeSums(s)); });
  expectSameResult(single, checkpointed);
  ASSERT_EQ(checkpoints.size(), 2u);
  const BakeSums first = decodeBakeSums(checkpoints[0], "checkpoint");
  EXPECT_EQ(first.samplesDone, 4);
  EXPECT_FALSE(first.complete());
  expectSameResult(single, bakeWithCheckpoints(f.scene, f.atlas, f.options, {}, &first));
  // A finished bake of 8 samples, given 24 more: the bytes of a straight 32-sample bake
  // (ambient occlusion, which casts as many rays as the bake takes samples, made again).
  const BakeSums finished = decodeBakeSums(checkpoints[1], "checkpoint");
  BakeOptions more = f.options;
  more.samples = 32;
  more.samplesPerPass = 0;  // another pass size: no matter
  expectSameResult(bake(f.scene, f.atlas, more),
                   bakeWithCheckpoints(f.scene, f.atlas, more, {}, &finished));
  // Asking fewer samples than it holds is refused, naming the file
  BakeOptions fewer = f.options;
  fewer.samples = 4;
  EXPECT_NE(errorOf([&] {
              bakeWithCheckpoints(f.scene, f.atlas, fewer, {}, &finished);
            }).find("checkpoint: holds 8 samples"),
            std::string::npos);
}

TEST(Farm, AShardResumedFromItsCheckpointIsTheSamePart) {
  Fixture f;
  const BakeSums straight = bakeShard(f.scene, f.atlas, f.options, Shard{1, 3});
  std::vector<BakeSums> checkpoints;
  bakeShard(f.scene, f.atlas, f.options, Shard{1, 3}, {}, nullptr,
            [&](const BakeSums& s) { checkpoints.push_back(s); });
  ASSERT_EQ(checkpoints.size(), 2u);
  const BakeSums resumed = bakeShard(f.scene, f.atlas, f.options, Shard{1, 3}, {}, &checkpoints[0]);
  EXPECT_EQ(encodeBakeSums(straight), encodeBakeSums(resumed));
  // Another shard's checkpoint does not resume this one
  EXPECT_NE(errorOf([&] {
              bakeShard(f.scene, f.atlas, f.options, Shard{2, 3}, {}, &checkpoints[0]);
            }).find("a checkpoint of shard 1 of 3"),
            std::string::npos);
  // Nor can a time budget bound a shard
  BakeOptions timed = f.options;
  timed.timeBudgetSeconds = 10;
  EXPECT_THROW(bakeShard(f.scene, f.atlas, timed, Shard{0, 2}), OptionsError);
}

TEST(Farm, PartsThatDoNotBelongTogetherAreRefusedNamingTheFiles) {
  Fixture f;
  const std::vector<BakeSums> parts = bakeParts(f.scene, f.atlas, f.options, 3);
  auto mergeError = [&](std::vector<BakeSums> given) {
    return errorOf([&] { mergeShards(f.scene, f.atlas, f.options, given); });
  };
  // A missing shard, a doubled one
  EXPECT_NE(mergeError({parts[0], parts[2]}).find("shard 1 of 3 missing"), std::string::npos);
  EXPECT_NE(mergeError({parts[0], parts[1], parts[1], parts[2]})
                .find("shard 1 of 3 given twice: part1 and part1"),
            std::string::npos);
  // Parts of other options (another seed), of another shard count
  BakeOptions reseeded = f.options;
  reseeded.seed = 9;
  BakeSums other = bakeShard(f.scene, f.atlas, reseeded, Shard{1, 3});
  other.source = "other";
  EXPECT_NE(mergeError({parts[0], other, parts[2]})
                .find("other: not of the same bake as part0: the options differ"),
            std::string::npos);
  BakeSums ofTwo = bakeShard(f.scene, f.atlas, f.options, Shard{1, 2});
  ofTwo.source = "ofTwo";
  EXPECT_NE(mergeError({parts[0], ofTwo, parts[2]})
                .find("ofTwo: shard 1 of 2, but part0 is shard 0 of 3"),
            std::string::npos);
  // A part of another scene (a light brighter; the same geometry, so the same atlas)
  Scene brighter = f.scene;
  brighter.lights[0].intensity *= 2.0f;
  BakeSums otherScene = bakeShard(brighter, f.atlas, f.options, Shard{2, 3});
  otherScene.source = "brighter";
  EXPECT_NE(mergeError({parts[0], parts[1], otherScene})
                .find("brighter: not of the same bake as part0: the scene differs"),
            std::string::npos);
  // A part of another atlas (another density), merged against this one
  const Atlas finer = packAt(f.scene, 14.0f);
  std::vector<BakeSums> finerParts;
  for (int i = 0; i < 3; ++i) {
    finerParts.push_back(bakeShard(f.scene, finer, f.options, Shard{i, 3}));
    finerParts.back().source = "finer" + std::to_string(i);
  }
  EXPECT_NE(errorOf([&] {
              mergeShards(f.scene, f.atlas, f.options, finerParts);
            }).find("finer0: not of the same bake as this bake: the atlas differs"),
            std::string::npos);
  // Another lightbake version
  BakeSums older = parts[1];
  older.version = "0.0.1";
  older.source = "older";
  EXPECT_NE(mergeError({parts[0], older, parts[2]}).find("older: made by lightbake 0.0.1"),
            std::string::npos);
  // An unfinished shard (a checkpoint)
  std::vector<BakeSums> checkpoints;
  bakeShard(f.scene, f.atlas, f.options, Shard{1, 3}, {}, nullptr,
            [&](const BakeSums& s) { checkpoints.push_back(s); });
  checkpoints[0].source = "half";
  EXPECT_NE(mergeError({parts[0], checkpoints[0], parts[2]}).find("half: holds 4 of 8 samples"),
            std::string::npos);
}

TEST(Farm, BrokenSumsFilesAreRefusedNamingTheFile) {
  Fixture f;
  const std::vector<std::uint8_t> bytes =
      encodeBakeSums(bakeShard(f.scene, f.atlas, f.options, Shard{0, 2}));
  EXPECT_NO_THROW(decodeBakeSums(bytes, "p"));
  auto decodeError = [](const std::vector<std::uint8_t>& b) {
    return errorOf([&] { decodeBakeSums(b, "p.lbpart"); });
  };
  // Truncated anywhere: in the header, in the columns, by the checksum's last byte
  for (std::size_t keep : {std::size_t(4), std::size_t(40), bytes.size() / 2, bytes.size() - 1}) {
    const std::string e =
        decodeError(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + keep));
    EXPECT_EQ(e.rfind("p.lbpart: ", 0), 0u) << keep << ": " << e;
    EXPECT_TRUE(e.find("truncated") != std::string::npos ||
                e.find("not a lightbake") != std::string::npos)
        << keep << ": " << e;
  }
  // A byte flipped in the columns, in the checksum
  for (std::size_t at : {bytes.size() / 2, bytes.size() - 3}) {
    std::vector<std::uint8_t> flipped = bytes;
    flipped[at] ^= 0x10;
    EXPECT_NE(decodeError(flipped).find("p.lbpart: checksum mismatch"), std::string::npos) << at;
  }
  // Another format version; not a sums file at all
  std::vector<std::uint8_t> future = bytes;
  future[8] = 2;
  EXPECT_NE(decodeError(future).find("p.lbpart: sums format version 2"), std::string::npos);
  std::vector<std::uint8_t> junk = bytes;
  junk[0] = 'X';
  EXPECT_NE(decodeError(junk).find("p.lbpart: not a lightbake sums file"), std::string::npos);
}

}  // namespace
}  // namespace lightbake::test

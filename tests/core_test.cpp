// Core helpers: large buffers with huge-page advice hold what they are assigned, whatever the
// advice does; union-find groups deterministically; UV islands join what shares a position and
// a UV.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include <lightbake/error.h>

#include "core/disjoint_sets.h"
#include "core/huge_pages.h"
#include "geometry/uv_islands.h"

namespace lightbake::test {
namespace {

TEST(HugePagesTest, AssignLargeHoldsNCopiesAndDropsTheOldContents) {
  std::vector<float> v(1000, 7.0f);
  // 12 MB: several 2 MiB-aligned blocks inside, and ragged ends around them.
  const std::size_t n = 3'000'001;
  assignLarge(v, n, 0.5f);
  ASSERT_EQ(v.size(), n);
  EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](float x) { return x == 0.5f; }));
  // Written after the advice and read back: the memory is ordinary memory.
  for (std::size_t i = 0; i < n; i += 4093) v[i] = static_cast<float>(i);
  for (std::size_t i = 0; i < n; i += 4093) ASSERT_EQ(v[i], static_cast<float>(i));

  std::vector<std::int32_t> small{1, 2, 3};
  assignLarge(small, 2, -1);
  EXPECT_EQ(small, (std::vector<std::int32_t>{-1, -1}));
  assignLarge(small, 0, 5);
  EXPECT_TRUE(small.empty());
}

TEST(HugePagesTest, AdviceOnRangesWithoutAWholeHugePageIsHarmless) {
  std::vector<std::uint8_t> bytes(100, 3);
  adviseHugePages(bytes.data(), bytes.size());  // no aligned 2 MiB block inside
  adviseHugePages(bytes.data() + 1, 0);
  adviseHugePages(nullptr, 0);
  EXPECT_TRUE(std::all_of(bytes.begin(), bytes.end(), [](std::uint8_t b) { return b == 3; }));
}

// A block of kLargeBufferBytes or more gets its own mapping: zero, writable to its last byte
// (its size no multiple of any page size), and released whole; one of them in a vector too.
TEST(HugePagesTest, BackedBlocksAreZeroWritableAndReleased) {
  for (int round = 0; round < 3; ++round) {
    const std::size_t bytes = 3 * kLargeBufferBytes + 4099;
    auto* p = static_cast<std::uint8_t*>(allocateBacked(bytes));
    ASSERT_NE(p, nullptr);
    EXPECT_TRUE(std::all_of(p, p + bytes, [](std::uint8_t b) { return b == 0; }));
    std::fill(p, p + bytes, std::uint8_t(7));
    EXPECT_EQ(p[bytes - 1], 7);
    releaseBacked(p, bytes);
  }
  std::vector<std::uint64_t, LargeBufferAllocator<std::uint64_t>> words(kLargeBufferBytes / 4, 5);
  words.push_back(6);  // grows into a second, larger block
  EXPECT_EQ(words.front(), 5u);
  EXPECT_EQ(words[kLargeBufferBytes / 4 - 1], 5u);
  EXPECT_EQ(words.back(), 6u);
}

TEST(DisjointSetsTest, RootsAreTheSmallestMembers) {
  DisjointSets sets(8);
  EXPECT_TRUE(sets.unite(5, 3));
  EXPECT_TRUE(sets.unite(7, 5));
  EXPECT_TRUE(sets.unite(6, 2));
  EXPECT_FALSE(sets.unite(3, 7));  // already one set
  for (std::uint32_t x : {3u, 5u, 7u}) EXPECT_EQ(sets.find(x), 3u);
  EXPECT_EQ(sets.find(6), 2u);
  EXPECT_TRUE(sets.unite(7, 2));
  for (std::uint32_t x : {2u, 3u, 5u, 6u, 7u}) EXPECT_EQ(sets.find(x), 2u);
  for (std::uint32_t x : {0u, 1u, 4u}) EXPECT_EQ(sets.find(x), x);
}

TEST(DisjointSetsTest, DenseLabelsNumberSetsInTheOrderOfTheirSmallestMembers) {
  DisjointSets sets(7);
  sets.unite(6, 1);
  sets.unite(4, 2);
  sets.unite(2, 5);
  std::uint32_t count = 0;
  EXPECT_EQ(sets.denseLabels(&count), (std::vector<std::uint32_t>{0, 1, 2, 3, 2, 2, 1}));
  EXPECT_EQ(count, 4u);
  EXPECT_TRUE(DisjointSets(0).denseLabels(&count).empty());
  EXPECT_EQ(count, 0u);
}

TEST(DisjointSetsTest, ResultsDoNotDependOnTheOrderOfUnions) {
  const std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs = {
      {9, 4}, {4, 17}, {1, 12}, {12, 30}, {30, 9}, {22, 23}, {25, 22}, {2, 28}, {28, 14}, {0, 31}};
  std::vector<std::uint32_t> expected;
  std::mt19937 random(12);
  for (int trial = 0; trial < 20; ++trial) {
    auto shuffled = pairs;
    std::shuffle(shuffled.begin(), shuffled.end(), random);
    DisjointSets sets(32);
    for (auto [a, b] : shuffled) trial % 2 ? sets.unite(a, b) : sets.unite(b, a);
    std::vector<std::uint32_t> roots(32);
    for (std::uint32_t x = 0; x < 32; ++x) roots[x] = sets.find(x);
    const std::vector<std::uint32_t> labels = sets.denseLabels();
    if (trial == 0) expected = labels;
    EXPECT_EQ(labels, expected);
    EXPECT_EQ(roots[17], 1u);  // 1, 4, 9, 12, 17, 30 are one set
    EXPECT_EQ(roots[25], 22u);
  }
}

// Triangles with their own three vertices each (as a file that splits every vertex), so that only
// values, never vertex indices, join them.
struct IslandScene {
  Scene scene;
  void add(std::uint32_t instance, std::array<glm::vec3, 3> p, std::array<glm::vec2, 3> uv,
           bool degenerate = false) {
    const auto first = static_cast<std::uint32_t>(scene.positions.size());
    for (int k = 0; k < 3; ++k) {
      scene.positions.push_back(p[k]);
      scene.texcoords1.push_back(uv[k]);
    }
    scene.triangles.emplace_back(first, first + 1, first + 2);
    scene.triangleInstance.push_back(instance);
    scene.triangleDegenerate.push_back(degenerate ? 1 : 0);
  }
};

// 0 and 1: a quad split along its diagonal (one edge, one -0 among its coordinates); 2: touches
// 1 at one corner only; 3: lies on 0's edge with other UVs (a seam); 4: a copy of 0 in another
// instance; 5: degenerate, on 0's corners.
IslandScene islandScene() {
  const glm::vec3 a(0, 0, 0), b(1, 0, 0), c(1, 1, 0), d(0, 1, 0), e(2, 1, 0), f(2, 2, 0);
  const glm::vec2 ua(0, 0), ub(0.5f, 0), uc(0.5f, 0.5f), ud(0, 0.5f), ue(1, 0.5f), uf(1, 1);
  IslandScene s;
  s.add(0, {a, b, c}, {ua, ub, uc});
  s.add(0, {glm::vec3(-0.0f, 0, 0), c, d}, {ua, uc, ud});
  s.add(0, {d, e, f}, {ud, ue, uf});
  s.add(0, {a, c, glm::vec3(1, -1, 0)}, {ua + 2.0f, uc + 2.0f, ub + 2.0f});
  s.add(1, {a, b, c}, {ua, ub, uc});
  s.add(0, {a, b, b}, {ua, ub, ub}, /*degenerate=*/true);
  return s;
}

TEST(UvIslandsTest, EdgesJoinTrianglesThatShareBothEndsPositionAndUv) {
  const IslandScene s = islandScene();
  std::uint32_t count = 0;
  EXPECT_EQ(uvIslands(s.scene, s.scene.texcoords1, IslandLink::Edge, &count),
            (std::vector<std::uint32_t>{0, 0, 1, 2, 3, 4}));
  EXPECT_EQ(count, 5u);
}

TEST(UvIslandsTest, CornersAlsoJoinTrianglesThatTouchAtOnePoint) {
  const IslandScene s = islandScene();
  std::uint32_t count = 0;
  EXPECT_EQ(uvIslands(s.scene, s.scene.texcoords1, IslandLink::Corner, &count),
            (std::vector<std::uint32_t>{0, 0, 0, 1, 2, 3}));
  EXPECT_EQ(count, 4u);
}

TEST(UvIslandsTest, OneUvSetMustHaveOneUvPerVertex) {
  const IslandScene s = islandScene();
  const std::vector<glm::vec2> tooFew(s.scene.vertexCount() - 1);
  EXPECT_THROW(uvIslands(s.scene, tooFew, IslandLink::Edge), CheckFailure);
}

}  // namespace
}  // namespace lightbake::test

// lscmHeld (src/unwrap/lscm.cpp), the LSCM that chart merging solves a smaller chart with while
// the larger one stays where it is, against known answers: a developable strip has an isometric
// flattening of zero conformal energy, so with some of its vertices held at a similarity image
// of that flattening, every free vertex must land on the same image. Too few held vertices, or
// a part that none reaches, cannot be solved.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <glm/glm.hpp>

#include "unwrap/lscm.h"

namespace lightbake::test {
namespace {

// A strip of columns x 3 cells over x in [0, 2], y in [0, 0.6], folded up by 40 degrees along
// x = 1; `flat` gets each vertex's isometric flattening, (x, y).
void foldedStrip(int columns, std::vector<glm::dvec3>& positions,
                 std::vector<glm::uvec3>& triangles, std::vector<glm::dvec2>& flat) {
  const double angle = 40.0 * M_PI / 180.0;
  for (int j = 0; j <= 3; ++j)
    for (int i = 0; i <= columns; ++i) {
      const double x = 2.0 * i / columns, y = 0.2 * j;
      flat.emplace_back(x, y);
      positions.push_back(
          x <= 1.0 ? glm::dvec3(x, y, 0.0)
                   : glm::dvec3(1.0 + (x - 1.0) * std::cos(angle), y, (x - 1.0) * std::sin(angle)));
    }
  auto at = [&](int i, int j) { return static_cast<unsigned>(j * (columns + 1) + i); };
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < columns; ++i) {
      triangles.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      triangles.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
}

// Free vertices first (as lscmHeld wants them), then the held ones; `isHeld` picks them.
template <typename IsHeld>
void heldLast(IsHeld isHeld, std::vector<glm::dvec3>& positions, std::vector<glm::uvec3>& triangles,
              std::vector<glm::dvec2>& flat, std::size_t& freeCount) {
  std::vector<unsigned> newIndex(positions.size());
  std::vector<glm::dvec3> p;
  std::vector<glm::dvec2> f;
  for (int pass = 0; pass < 2; ++pass)
    for (unsigned v = 0; v < positions.size(); ++v)
      if (isHeld(v) == (pass == 1)) {
        newIndex[v] = static_cast<unsigned>(p.size());
        p.push_back(positions[v]);
        f.push_back(flat[v]);
      }
  freeCount = 0;
  for (unsigned v = 0; v < positions.size(); ++v) freeCount += isHeld(v) ? 0 : 1;
  for (glm::uvec3& t : triangles) t = glm::uvec3(newIndex[t.x], newIndex[t.y], newIndex[t.z]);
  positions = p;
  flat = f;
}

TEST(LscmHeld, FreeVerticesLandOnTheHeldSimilarityOfAnIsometricFlattening) {
  for (int columns : {4, 40}) {  // a few unknowns and many
    std::vector<glm::dvec3> positions;
    std::vector<glm::uvec3> triangles;
    std::vector<glm::dvec2> flat;
    foldedStrip(columns, positions, triangles, flat);
    // The first column held: the rest of the strip, across the fold, is free.
    std::size_t freeCount = 0;
    heldLast([&](unsigned v) { return v % (columns + 1) == 0; }, positions, triangles, flat,
             freeCount);
    // The image: 12 texels a metre, turned by 30 degrees, moved.
    const double s = 12.0, c = std::cos(M_PI / 6), n = std::sin(M_PI / 6);
    auto image = [&](glm::dvec2 f) {
      return glm::dvec2(s * (c * f.x - n * f.y) + 5.0, s * (n * f.x + c * f.y) - 3.0);
    };
    std::vector<glm::dvec2> held;
    for (std::size_t v = freeCount; v < positions.size(); ++v) held.push_back(image(flat[v]));
    const std::vector<glm::dvec2> uv = lscmHeld(positions, triangles, freeCount, held);
    ASSERT_EQ(uv.size(), freeCount) << columns << " columns";
    for (std::size_t v = 0; v < freeCount; ++v) {
      EXPECT_NEAR(uv[v].x, image(flat[v]).x, 1e-9) << "vertex " << v << ", " << columns;
      EXPECT_NEAR(uv[v].y, image(flat[v]).y, 1e-9) << "vertex " << v << ", " << columns;
    }
  }
}

TEST(LscmHeld, TooFewHeldOrAPartNoneReachesCannotBeSolved) {
  std::vector<glm::dvec3> positions;
  std::vector<glm::uvec3> triangles;
  std::vector<glm::dvec2> flat;
  foldedStrip(4, positions, triangles, flat);
  std::size_t freeCount = 0;
  // One held vertex leaves the scale and turn free.
  heldLast([](unsigned v) { return v == 0; }, positions, triangles, flat, freeCount);
  EXPECT_TRUE(lscmHeld(positions, triangles, freeCount, {glm::dvec2(0.0)}).empty());
  // A triangle with two corners held is solved (the third at the right angle's place); one
  // with none held, beside two held vertices that no triangle uses, is not.
  const std::vector<glm::dvec3> p = {{0, 0, 5}, {1, 0, 5}, {0, 1, 5}, {0, 0, 0}, {1, 0, 0}};
  const std::vector<glm::dvec2> two = {glm::dvec2(0, 0), glm::dvec2(2, 0)};
  const std::vector<glm::dvec3> corner = {{0, 1, 0}, {0, 0, 0}, {1, 0, 0}};
  const std::vector<glm::dvec2> uv = lscmHeld(corner, {{1, 2, 0}}, 1, two);
  ASSERT_EQ(uv.size(), 1u);
  EXPECT_NEAR(uv[0].x, 0.0, 1e-12);
  EXPECT_NEAR(uv[0].y, 2.0, 1e-12);
  EXPECT_TRUE(lscmHeld(p, {{0, 1, 2}}, 3, two).empty());
}

}  // namespace
}  // namespace lightbake::test

// LSCM (src/unwrap/lscm.cpp) against known answers: a developable surface (a bent strip, a
// cylinder's side) has an isometric flattening, which has zero conformal energy, so with the
// scale normalized to the 3D area LSCM must return it: every edge keeps its 3D length. A
// non-developable band must still come out conformal to first order (angles kept within a
// few degrees), unfolded and with the UV area equal to the 3D area.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <glm/glm.hpp>

#include "unwrap/lscm.h"

namespace lightbake::test {
namespace {

struct Mesh {
  std::vector<glm::dvec3> positions;
  std::vector<glm::uvec3> triangles;
};

// A grid of (columns+1) x (rows+1) vertices at place(i, j), two triangles per cell.
template <typename Place>
Mesh grid(int columns, int rows, Place place) {
  Mesh m;
  for (int j = 0; j <= rows; ++j)
    for (int i = 0; i <= columns; ++i) m.positions.push_back(place(i, j));
  auto at = [&](int i, int j) { return static_cast<unsigned>(j * (columns + 1) + i); };
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) {
      m.triangles.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      m.triangles.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  return m;
}

double signedArea(const glm::dvec2& a, const glm::dvec2& b, const glm::dvec2& c) {
  return 0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

void expectIsometric(const Mesh& m, const std::vector<glm::dvec2>& uv) {
  ASSERT_EQ(uv.size(), m.positions.size());
  for (const glm::uvec3& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      const unsigned a = t[k], b = t[(k + 1) % 3];
      const double length3D = glm::length(m.positions[b] - m.positions[a]);
      EXPECT_NEAR(glm::length(uv[b] - uv[a]), length3D, 1e-9 * (1.0 + length3D));
    }
    EXPECT_GT(signedArea(uv[t.x], uv[t.y], uv[t.z]), 0.0);  // winding kept
  }
}

// A strip folded along two lines: three planar panels at 0, 40 and -25 degrees, `columns`
// cells along (4 per metre) and 3 across.
Mesh bentStrip(int columns) {
  return grid(columns, 3, [&](int i, int j) {
    const double x = 3.0 * i / columns, y = 0.3 * j;
    if (x <= 1.0) return glm::dvec3(x, y, 0.0);
    const double a1 = 40.0 * M_PI / 180.0;
    if (x <= 2.0) return glm::dvec3(1.0 + (x - 1.0) * std::cos(a1), y, (x - 1.0) * std::sin(a1));
    const glm::dvec3 knee(1.0 + std::cos(a1), 0.0, std::sin(a1));
    const double a2 = -25.0 * M_PI / 180.0;
    return glm::dvec3(knee.x + (x - 2.0) * std::cos(a2), y, knee.z + (x - 2.0) * std::sin(a2));
  });
}

TEST(Lscm, BentStripFlattensIsometrically) {
  for (int columns : {3, 12}) {  // 14 unknowns and 50
    SCOPED_TRACE(columns);
    const Mesh m = bentStrip(columns);
    expectIsometric(m, lscm(m.positions, m.triangles));
  }
}

TEST(Lscm, CylinderSideFlattensIsometrically) {
  // 120 degrees of a cylinder's side (hundreds of unknowns).
  const int columns = 24, rows = 10;
  const Mesh m = grid(columns, rows, [&](int i, int j) {
    const double a = (120.0 * M_PI / 180.0) * i / columns;
    return glm::dvec3(0.7 * std::cos(a), 0.7 * std::sin(a), 0.15 * j);
  });
  expectIsometric(m, lscm(m.positions, m.triangles));
}

TEST(Lscm, SphereBandIsNearlyConformalWithTheAreaKept) {
  // A band of a sphere from 8 to 50 degrees off the pole: not developable, so lengths change,
  // but angles stay.
  const int columns = 16, rows = 6;
  const Mesh m = grid(columns, rows, [&](int i, int j) {
    const double phi = 2.0 * M_PI * i / columns, theta = (50.0 * M_PI / 180.0) * (j + 1) / rows;
    return glm::dvec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                      std::cos(theta));
  });
  // The grid's last column lies on the first but has vertices of its own: the band is cut open
  // along one meridian.
  const std::vector<glm::dvec2> uv = lscm(m.positions, m.triangles);
  ASSERT_EQ(uv.size(), m.positions.size());
  double areaUV = 0.0, area3D = 0.0;
  for (const glm::uvec3& t : m.triangles) {
    const double a = signedArea(uv[t.x], uv[t.y], uv[t.z]);
    EXPECT_GT(a, 0.0);
    areaUV += a;
    area3D += 0.5 * glm::length(glm::cross(m.positions[t.y] - m.positions[t.x],
                                           m.positions[t.z] - m.positions[t.x]));
    for (int k = 0; k < 3; ++k) {
      const unsigned p = t[k], q = t[(k + 1) % 3], r = t[(k + 2) % 3];
      auto angle = [](glm::dvec3 u, glm::dvec3 v) {
        return std::acos(glm::dot(glm::normalize(u), glm::normalize(v)));
      };
      const double angle3D =
          angle(m.positions[q] - m.positions[p], m.positions[r] - m.positions[p]);
      const double angleUV = angle(glm::dvec3(uv[q] - uv[p], 0.0), glm::dvec3(uv[r] - uv[p], 0.0));
      EXPECT_NEAR(angleUV, angle3D, 4.0 * M_PI / 180.0);
    }
  }
  EXPECT_NEAR(areaUV, area3D, 1e-9 * area3D);
}

// Systems whose band envelope passes 2^22 entries go to Eigen's sparse LDLT: a 170 x 170 grid
// (29,000 unknowns, an envelope of about 5M). It must flatten a cylinder's side as the
// envelope does, and refuse two grids that share no vertex (the one without the pins is free
// to move: the system is singular, which rounding would otherwise hide as a tiny pivot).
TEST(Lscm, LargeSystemsFlattenAndRefuseSingularOnes) {
  const int n = 170;
  const Mesh m = grid(n, n, [&](int i, int j) {
    const double a = (90.0 * M_PI / 180.0) * i / n;
    return glm::dvec3(3.0 * std::cos(a), 3.0 * std::sin(a), 0.02 * j);
  });
  expectIsometric(m, lscm(m.positions, m.triangles));
  Mesh two = m;
  for (const glm::dvec3& p : m.positions) two.positions.push_back(p + glm::dvec3(0.0, 0.0, 10.0));
  const auto offset = static_cast<unsigned>(m.positions.size());
  for (const glm::uvec3& t : m.triangles) two.triangles.push_back(t + glm::uvec3(offset));
  EXPECT_TRUE(lscm(two.positions, two.triangles).empty());
}

TEST(Lscm, TooFewVerticesGiveNothing) {
  EXPECT_TRUE(lscm({}, {}).empty());
  EXPECT_TRUE(lscm({glm::dvec3(0.0), glm::dvec3(1.0, 0.0, 0.0)}, {glm::uvec3(0, 1, 1)}).empty());
}

}  // namespace
}  // namespace lightbake::test

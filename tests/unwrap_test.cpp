// unwrap (and, where a property is only visible in the final UVs, pack) on scenes built in code.
// Every expectation is a known answer worked out from the scene's own numbers: areas, densities
// and distortion are measured here from the 3D positions and the UVs, independently of the
// library's own measurements.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/pack.h>
#include <lightbake/scene.h>
#include <lightbake/unwrap.h>
#include <tbb/global_control.h>

#include "test_scenes.h"

namespace lightbake::test {
namespace {

using nlohmann::json;

constexpr double kCos45 = 0.70710678118654752;

// ---------------------------------------------------------------------------------------------
// Helpers.

// The chart's UVs (texels) of its i-th triangle.
void chartUVs(const Chart& c, std::size_t i, glm::dvec2 q[3]) {
  for (int k = 0; k < 3; ++k) q[k] = glm::dvec2(c.uvs[3 * i + k]);
}

// Do the interiors of two UV triangles overlap (by more than `eps` texels on every separating
// axis)? Shared edges and corners do not count.
bool trianglesOverlap(const glm::dvec2 a[3], const glm::dvec2 b[3], double eps = 1e-4) {
  for (const glm::dvec2* s : {a, b})
    for (int e = 0; e < 3; ++e) {
      const glm::dvec2 d = s[(e + 1) % 3] - s[e];
      const double len = glm::length(d);
      if (!(len > 0)) continue;
      const glm::dvec2 axis = glm::dvec2(-d.y, d.x) / len;
      double loA = INFINITY, hiA = -INFINITY, loB = INFINITY, hiB = -INFINITY;
      for (int k = 0; k < 3; ++k) {
        loA = std::min(loA, glm::dot(axis, a[k]));
        hiA = std::max(hiA, glm::dot(axis, a[k]));
        loB = std::min(loB, glm::dot(axis, b[k]));
        hiB = std::max(hiB, glm::dot(axis, b[k]));
      }
      if (std::min(hiA, hiB) - std::max(loA, loB) <= eps) return false;
    }
  return true;
}

// Pairs of triangles of one chart whose UVs overlap (brute force).
int selfOverlaps(const Chart& c) {
  int count = 0;
  for (std::size_t i = 0; i < c.triangles.size(); ++i)
    for (std::size_t j = i + 1; j < c.triangles.size(); ++j) {
      glm::dvec2 a[3], b[3];
      chartUVs(c, i, a);
      chartUVs(c, j, b);
      count += trianglesOverlap(a, b);
    }
  return count;
}

// Every non-degenerate triangle is in exactly one chart, chartOfTriangle says which, and
// degenerate ones are in none.
void expectPartition(const Scene& scene, const Charts& charts) {
  ASSERT_EQ(charts.chartOfTriangle.size(), scene.triangles.size());
  std::vector<int> seen(scene.triangles.size(), 0);
  for (std::size_t c = 0; c < charts.charts.size(); ++c) {
    const Chart& chart = charts.charts[c];
    ASSERT_EQ(chart.uvs.size(), 3 * chart.triangles.size()) << "chart " << c;
    EXPECT_FALSE(chart.triangles.empty()) << "chart " << c;
    for (std::uint32_t t : chart.triangles) {
      ASSERT_LT(t, scene.triangles.size());
      if (t == chart.triangles.front()) {
        EXPECT_EQ(scene.triangleInstance[t], chart.instance) << "chart " << c;
      }
      ++seen[t];
      EXPECT_EQ(charts.chartOfTriangle[t], static_cast<std::int32_t>(c)) << "triangle " << t;
      // A chart may span the primitives of one object (node and mesh); `instance` is its
      // first triangle's.
      const PrimitiveInstance& own = scene.instances[scene.triangleInstance[t]];
      const PrimitiveInstance& first = scene.instances[chart.instance];
      EXPECT_EQ(own.node, first.node) << "triangle " << t;
      EXPECT_EQ(own.mesh, first.mesh) << "triangle " << t;
    }
  }
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) {
      EXPECT_EQ(seen[t], 0) << "degenerate triangle " << t;
      EXPECT_EQ(charts.chartOfTriangle[t], -1) << "degenerate triangle " << t;
    } else {
      EXPECT_EQ(seen[t], 1) << "triangle " << t;
    }
  }
}

// A rotation of `degrees` about X as a glTF quaternion (x, y, z, w).
json rotationX(double degrees) {
  const double h = 0.5 * degrees * kPi / 180.0;
  return json::array({std::sin(h), 0.0, 0.0, std::cos(h)});
}

class UnwrapModes : public ::testing::TestWithParam<UnwrapMode> {};

// ---------------------------------------------------------------------------------------------
// A unit cube: six charts, one per face, each 1 m^2 at T^2 texels, undistorted.

TEST_P(UnwrapModes, CubeHasSixUndistortedFaces) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f)})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.triangles.size(), 12u);

  for (float T : {8.0f, 32.0f, 100.0f}) {
    SCOPED_TRACE("T = " + std::to_string(T));
    UnwrapOptions o;
    o.mode = GetParam();
    o.texelsPerUnit = T;
    const Charts charts = unwrap(scene, o);
    EXPECT_EQ(charts.mode, GetParam());
    EXPECT_EQ(charts.texelsPerUnit, T);
    ASSERT_EQ(charts.charts.size(), 6u);
    expectPartition(scene, charts);
    std::set<std::uint32_t> faces;  // makeCube: triangles 2f and 2f+1 are face f
    for (const Chart& c : charts.charts) {
      ASSERT_EQ(c.triangles.size(), 2u);
      EXPECT_EQ(c.triangles[0] / 2, c.triangles[1] / 2) << "a chart mixes two faces";
      faces.insert(c.triangles[0] / 2);
      EXPECT_TRUE(c.planar);
      double uvArea = 0.0;
      for (std::size_t i = 0; i < 2; ++i) {
        const std::uint32_t t = c.triangles[i];
        const glm::dvec3 p[3] = {corner(scene, t, 0), corner(scene, t, 1), corner(scene, t, 2)};
        glm::dvec2 q[3];
        chartUVs(c, i, q);
        uvArea += area2(q);
        EXPECT_NEAR(area3(scene, t), 0.5, 1e-9);
        EXPECT_NEAR(std::sqrt(area2(q) / area3(scene, t)), T, 1e-4 * T) << "triangle " << t;
        const Sigma s = singularValues(p, q);
        EXPECT_NEAR(s.max, T, 1e-4 * T);
        EXPECT_NEAR(s.min, T, 1e-4 * T);
        EXPECT_NEAR(s.max / s.min, 1.0, 1e-4);
        // Chart-local: the chart starts near the origin.
        for (const glm::dvec2& uv : q) {
          EXPECT_GE(uv.x, 0.0);
          EXPECT_GE(uv.y, 0.0);
        }
      }
      EXPECT_NEAR(uvArea, 1.0 * T * T, 1e-3 * T * T);
    }
    EXPECT_EQ(faces.size(), 6u);
  }
}

// ---------------------------------------------------------------------------------------------
// Coplanar quads sharing an edge are one chart without a seam: the corners at the shared edge
// get identical UVs, in the chart and after packing.

// A 2 x 1 m plane: two 1 m quads sharing the edge x = 1. `splitVertices` gives each quad its
// own four vertices (the file splits them, as for different TEXCOORD_0); otherwise 6 shared.
MeshData twoQuads(bool splitVertices) {
  MeshData m;
  if (!splitVertices) {
    m = gridPlane(2, 1, 1.0f);
    return m;
  }
  for (int q = 0; q < 2; ++q) {
    const float x = static_cast<float>(q);
    const std::uint32_t base = static_cast<std::uint32_t>(m.positions.size());
    m.positions.insert(m.positions.end(), {{x, 0, 1}, {x + 1, 0, 1}, {x + 1, 0, 0}, {x, 0, 0}});
    m.normals.insert(m.normals.end(), 4, glm::vec3(0, 1, 0));
    m.uv0.insert(m.uv0.end(), {{0.5f * q, 1}, {0.5f * q + 0.5f, 1}, {0.5f * q + 0.5f, 0}, {0, 0}});
    for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
  }
  return m;
}

TEST_P(UnwrapModes, CoplanarQuadsShareOneSeamlessChart) {
  for (bool split : {false, true}) {
    SCOPED_TRACE(split ? "split vertices" : "shared vertices");
    GltfBuilder b;
    b.addNode({{"mesh", b.addMesh({twoQuads(split)})}});
    const Scene scene = loadBuilt(b);
    ASSERT_EQ(scene.triangles.size(), 4u);
    ASSERT_EQ(scene.vertexCount(), split ? 8u : 6u);
    UnwrapOptions o;
    o.mode = GetParam();
    o.texelsPerUnit = 16.0f;
    const Charts charts = unwrap(scene, o);
    ASSERT_EQ(charts.charts.size(), 1u);
    expectPartition(scene, charts);
    EXPECT_EQ(charts.charts[0].triangles.size(), 4u);

    // Total UV area: 2 m^2 at 16^2.
    double uvArea = 0.0;
    for (std::size_t i = 0; i < 4; ++i) {
      glm::dvec2 q[3];
      chartUVs(charts.charts[0], i, q);
      uvArea += area2(q);
    }
    EXPECT_NEAR(uvArea, 2.0 * 256.0, 1e-3 * 512.0);

    const Atlas atlas = pack(scene, charts, PackOptions{});
    ASSERT_EQ(atlas.uvs.cornerUVs.size(), 12u);
    // Every pair of corners at the same position (both ends of the shared edge, and the two
    // triangles of each quad along their diagonal) carries one UV, bit for bit.
    int sharedEdgeCorners = 0;
    for (std::uint32_t t = 0; t < 4; ++t)
      for (std::uint32_t u = 0; u < 4; ++u)
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) {
            if (scene.positions[scene.triangles[t][i]] != scene.positions[scene.triangles[u][j]])
              continue;
            const glm::vec2 a = atlas.uvs.cornerUVs[3 * t + i];
            const glm::vec2 c = atlas.uvs.cornerUVs[3 * u + j];
            EXPECT_EQ(a.x, c.x) << "triangles " << t << ", " << u;
            EXPECT_EQ(a.y, c.y) << "triangles " << t << ", " << u;
            if (t / 2 != u / 2) ++sharedEdgeCorners;
          }
    // The shared edge's two ends: each seen from both quads, in both orders (at least 2 x 2).
    EXPECT_GE(sharedEdgeCorners, 4);
  }
}

// ---------------------------------------------------------------------------------------------
// A quad tilted 45 degrees about X: charts mode keeps it undistorted, axis mode compresses it
// by exactly cos 45 in the direction across X and keeps the full density along X.

// Two coincident quads (an OBJ face written twice) share all four edges, so every edge has
// more than two triangles; each quad's two halves must still make one chart.
TEST_P(UnwrapModes, CoincidentQuadsKeepTheirHalvesTogether) {
  const auto dir = tempDir("UnwrapCoincidentQuads");
  writeText(dir / "twice.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
            "f 1 2 3 4\nf 1 2 3 4\n");
  const Scene scene = loadScene(dir / "twice.obj");
  ASSERT_EQ(scene.triangles.size(), 4u);
  UnwrapOptions options;
  options.mode = GetParam();
  const Charts charts = unwrap(scene, options);
  EXPECT_EQ(charts.charts.size(), 2u);
  for (const Chart& c : charts.charts) EXPECT_EQ(c.triangles.size(), 2u);
  std::filesystem::remove_all(dir);
}

TEST_P(UnwrapModes, RampAt45Degrees) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(2.0f)})}, {"rotation", rotationX(45.0)}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.triangles.size(), 2u);
  for (std::uint32_t t = 0; t < 2; ++t) {
    const glm::dvec3 n = glm::normalize(glm::cross(corner(scene, t, 1) - corner(scene, t, 0),
                                                   corner(scene, t, 2) - corner(scene, t, 0)));
    ASSERT_NEAR(std::abs(n.y), kCos45, 1e-6);
    ASSERT_NEAR(std::abs(n.z), kCos45, 1e-6);
  }

  const double T = 32.0;
  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = static_cast<float>(T);
  const Charts charts = unwrap(scene, o);
  ASSERT_EQ(charts.charts.size(), 1u);
  expectPartition(scene, charts);
  const Chart& c = charts.charts[0];
  double uvArea = 0.0;
  for (std::size_t i = 0; i < c.triangles.size(); ++i) {
    const std::uint32_t t = c.triangles[i];
    const glm::dvec3 p[3] = {corner(scene, t, 0), corner(scene, t, 1), corner(scene, t, 2)};
    glm::dvec2 q[3];
    chartUVs(c, i, q);
    uvArea += area2(q);
    const Sigma s = singularValues(p, q);
    if (GetParam() == UnwrapMode::Charts) {
      EXPECT_NEAR(s.max / s.min, 1.0, 1e-4);
      EXPECT_NEAR(std::sqrt(area2(q) / area3(scene, t)), T, 1e-4 * T);
    } else {
      EXPECT_NEAR(s.min / s.max, kCos45, 1e-4);
      EXPECT_NEAR(s.max, T, 1e-4 * T);  // along X, untouched by the tilt
      EXPECT_NEAR(s.min, T * kCos45, 1e-4 * T);
      // The direction of full density is X: the UV edge of the corners along X has T texels/m.
      for (int e = 0; e < 3; ++e) {
        const glm::dvec3 d3 = p[(e + 1) % 3] - p[e];
        if (std::abs(d3.y) > 1e-6 || std::abs(d3.z) > 1e-6) continue;
        EXPECT_NEAR(glm::length(q[(e + 1) % 3] - q[e]), T * glm::length(d3), 1e-4 * T);
      }
    }
  }
  // The quad is 2 x 2 m.
  const double expected = GetParam() == UnwrapMode::Charts ? 4.0 * T * T : 4.0 * T * T * kCos45;
  EXPECT_NEAR(uvArea, expected, 1e-4 * expected);
}

// ---------------------------------------------------------------------------------------------
// extras.lightbake.texelScale scales the density of that node's instance only, and a mesh placed
// by two nodes gets charts for both placements.

TEST_P(UnwrapModes, TexelScaleAndInstancing) {
  GltfBuilder b;
  const int mesh = b.addMesh({makeCube(0.5f)}, "cube");
  b.addNode({{"mesh", mesh}, {"name", "plain"}});
  b.addNode({{"mesh", mesh},
             {"name", "scaled"},
             {"translation", {3.0, 0.0, 0.0}},
             {"extras", {{"lightbake", {{"texelScale", 2.0}}}}}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.instances.size(), 2u);
  ASSERT_EQ(scene.triangles.size(), 24u);

  const double T = 10.0;
  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = static_cast<float>(T);
  const Charts charts = unwrap(scene, o);
  expectPartition(scene, charts);
  int perInstance[2] = {0, 0};
  for (const Chart& c : charts.charts) {
    ASSERT_LT(c.instance, 2u);
    ++perInstance[c.instance];
    const PrimitiveInstance& inst = scene.instances[c.instance];
    const double want = inst.name == "scaled" ? 2.0 * T : T;
    for (std::size_t i = 0; i < c.triangles.size(); ++i) {
      glm::dvec2 q[3];
      chartUVs(c, i, q);
      EXPECT_NEAR(std::sqrt(area2(q) / area3(scene, c.triangles[i])), want, 1e-4 * want)
          << inst.name << " triangle " << c.triangles[i];
    }
  }
  EXPECT_EQ(perInstance[0], 6);
  EXPECT_EQ(perInstance[1], 6);
  for (const PrimitiveInstance& inst : scene.instances)
    EXPECT_FLOAT_EQ(inst.texelScale, inst.name == "scaled" ? 2.0f : 1.0f) << inst.name;

  // The packed UVs keep both densities.
  const Atlas atlas = pack(scene, charts, PackOptions{});
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    glm::dvec2 q[3];
    atlasTexels(atlas, t, q);
    const double want = scene.instances[scene.triangleInstance[t]].name == "scaled" ? 2.0 * T : T;
    EXPECT_NEAR(std::sqrt(area2(q) / area3(scene, t)), want, 1e-3 * want) << "triangle " << t;
  }
  const AtlasStats stats = measureAtlas(scene, atlas, PackOptions{}.padding);
  EXPECT_NEAR(stats.densityMean, T, 1e-3 * T);  // per texelScale 1
}

// ---------------------------------------------------------------------------------------------
// A ramp winding 1.5 turns round a vertical axis, every face facing up: in axis mode its
// projection onto ZX covers half a turn twice, so the chart must be split; no chart may
// overlap itself and every triangle must still be in a chart.

TEST_P(UnwrapModes, SelfOverlappingHelixIsSplit) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({helixRamp(1.5, 32, 1.0, 2.0, 0.2)})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.triangles.size(), 96u);
  ASSERT_EQ(scene.stats.degenerateTriangles, 0u);
  // Every face faces up, so axis mode puts them all on one projection (the premise).
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    const glm::dvec3 n = glm::normalize(glm::cross(corner(scene, t, 1) - corner(scene, t, 0),
                                                   corner(scene, t, 2) - corner(scene, t, 0)));
    ASSERT_GT(n.y, 0.99) << "triangle " << t;
  }

  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = 16.0f;
  const Charts charts = unwrap(scene, o);
  expectPartition(scene, charts);
  if (GetParam() == UnwrapMode::Axis) {
    EXPECT_GE(charts.charts.size(), 2u);
  }
  for (std::size_t c = 0; c < charts.charts.size(); ++c)
    EXPECT_EQ(selfOverlaps(charts.charts[c]), 0) << "chart " << c;

  // And after packing, no two triangles of one chart overlap either (the texel-level check of
  // the whole atlas is in pack_test.cpp).
  const Atlas atlas = pack(scene, charts, PackOptions{});
  for (std::size_t c = 0; c < atlas.charts.charts.size(); ++c) {
    const Chart& chart = atlas.charts.charts[c];
    for (std::size_t i = 0; i < chart.triangles.size(); ++i)
      for (std::size_t j = i + 1; j < chart.triangles.size(); ++j) {
        glm::dvec2 a[3], q[3];
        atlasTexels(atlas, chart.triangles[i], a);
        atlasTexels(atlas, chart.triangles[j], q);
        if (atlas.uvs.trianglePage[chart.triangles[i]] ==
            atlas.uvs.trianglePage[chart.triangles[j]]) {
          EXPECT_FALSE(trianglesOverlap(a, q))
              << "triangles " << chart.triangles[i] << ", " << chart.triangles[j];
        }
      }
  }
}

// ---------------------------------------------------------------------------------------------
// Degenerate triangles are in no chart, and after packing their corners lie inside [0,1] on the
// page of a chart that shares their vertices.

TEST_P(UnwrapModes, DegenerateTriangleHasNoChart) {
  MeshData m = gridPlane(2, 2, 1.0f);  // 9 vertices, 8 triangles
  // A zero-area triangle along the edge from vertex 0 (0,0,0) to vertex 1 (1,0,0), through a new
  // vertex at its midpoint.
  m.positions.push_back({0.5f, 0.0f, 0.0f});
  m.normals.push_back({0, 1, 0});
  const std::uint32_t mid = static_cast<std::uint32_t>(m.positions.size() - 1);
  for (std::uint32_t v : {0u, mid, 1u}) m.indices.push_back(v);
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({m})}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, glm::vec3(5, 0, 0))})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.triangles.size(), 9u + 12u);
  const std::uint32_t bad = 8;
  ASSERT_EQ(scene.triangleDegenerate[bad], 1);
  ASSERT_EQ(scene.stats.degenerateTriangles, 1u);

  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = 16.0f;
  const Charts charts = unwrap(scene, o);
  expectPartition(scene, charts);
  EXPECT_EQ(charts.chartOfTriangle[bad], -1);

  PackOptions po;
  po.maxSize = 32;  // the plane (32 x 32 texels) and the cube cannot share a page
  po.padding = 1;
  const Atlas atlas = pack(scene, charts, po);
  EXPECT_EQ(atlas.charts.chartOfTriangle[bad], -1);
  ASSERT_EQ(atlas.uvs.cornerUVs.size(), 3 * scene.triangles.size());
  for (int k = 0; k < 3; ++k) {
    const glm::vec2 uv = atlas.uvs.cornerUVs[3 * bad + k];
    EXPECT_TRUE(uv.x >= 0 && uv.x <= 1 && uv.y >= 0 && uv.y <= 1)
        << "corner " << k << ": " << uv.x << ", " << uv.y;
  }
  // The page of the good triangles that share its vertices 0 and 1 (all in one chart).
  std::set<int> neighbourPages;
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (t == bad) continue;
    for (int k = 0; k < 3; ++k)
      if (scene.triangles[t][k] == scene.triangles[bad][0] ||
          scene.triangles[t][k] == scene.triangles[bad][2]) {
        neighbourPages.insert(atlas.uvs.trianglePage[t]);
        // Its corner at that vertex takes the vertex's UV there (so export adds no vertex).
        const int j = scene.triangles[t][k] == scene.triangles[bad][0] ? 0 : 2;
        EXPECT_EQ(atlas.uvs.cornerUVs[3 * t + k], atlas.uvs.cornerUVs[3 * bad + j])
            << "triangle " << t;
      }
  }
  ASSERT_EQ(neighbourPages.size(), 1u);
  EXPECT_EQ(atlas.uvs.trianglePage[bad], *neighbourPages.begin());
  // Its UVs lie within the bounds of the plane's chart on that page.
  glm::dvec2 lo(INFINITY), hi(-INFINITY);
  for (std::uint32_t t = 0; t < 8; ++t)
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, glm::dvec2(atlas.uvs.cornerUVs[3 * t + k]));
      hi = glm::max(hi, glm::dvec2(atlas.uvs.cornerUVs[3 * t + k]));
    }
  for (int k = 0; k < 3; ++k) {
    const glm::dvec2 uv(atlas.uvs.cornerUVs[3 * bad + k]);
    EXPECT_TRUE(uv.x >= lo.x && uv.x <= hi.x && uv.y >= lo.y && uv.y <= hi.y) << "corner " << k;
  }
  const AtlasStats stats = measureAtlas(scene, atlas, po.padding);
  EXPECT_EQ(stats.degenerateTriangles, 1u);
  EXPECT_EQ(stats.uvsOutside, 0);
}

// ---------------------------------------------------------------------------------------------
// Impossible densities are errors, not empty or infinite charts.

TEST(UnwrapOptionsTest, NonPositiveOrNonFiniteDensityIsAnError) {
  GltfBuilder b = makeQuadScene();
  const Scene scene = loadBuilt(b);
  for (UnwrapMode mode : {UnwrapMode::Axis, UnwrapMode::Charts})
    for (float T :
         {0.0f, -1.0f, std::numeric_limits<float>::quiet_NaN(),
          std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()}) {
      UnwrapOptions o;
      o.mode = mode;
      o.texelsPerUnit = T;
      EXPECT_THROW(unwrap(scene, o), Error) << modeName(mode) << " T = " << T;
    }
  // The control: a positive density works.
  UnwrapOptions o;
  o.texelsPerUnit = 1e-3f;
  EXPECT_EQ(unwrap(scene, o).charts.size(), 1u);
}

TEST(UnwrapOptionsTest, BadNormalConesAreErrors) {
  GltfBuilder b = makeQuadScene();
  const Scene scene = loadBuilt(b);
  for (auto [planar, curved] : {std::pair{-1.0f, 60.0f}, std::pair{90.0f, 60.0f},
                                std::pair{3.0f, 0.0f}, std::pair{3.0f, 180.0f}}) {
    UnwrapOptions o;
    o.planarConeDegrees = planar;
    o.curvedConeDegrees = curved;
    EXPECT_THROW(unwrap(scene, o), Error) << planar << ", " << curved;
  }
}

// ---------------------------------------------------------------------------------------------
// The same scene unwraps the same way every time.

TEST_P(UnwrapModes, Deterministic) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({helixRamp(1.5, 32, 1.0, 2.0, 0.2)})}});
  b.addNode(
      {{"mesh", b.addMesh({makeCube(0.5f, glm::vec3(0, 3, 0))})}, {"rotation", rotationX(30.0)}});
  const Scene scene = loadBuilt(b);
  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = 20.0f;
  const Charts a = unwrap(scene, o), c = unwrap(scene, o);
  ASSERT_EQ(a.charts.size(), c.charts.size());
  EXPECT_EQ(a.chartOfTriangle, c.chartOfTriangle);
  for (std::size_t i = 0; i < a.charts.size(); ++i) {
    EXPECT_EQ(a.charts[i].instance, c.charts[i].instance);
    EXPECT_EQ(a.charts[i].triangles, c.charts[i].triangles);
    EXPECT_EQ(a.charts[i].uvs, c.charts[i].uvs);
    EXPECT_EQ(a.charts[i].planar, c.charts[i].planar);
  }
}

// Charts joined after they are grown (chart_merge.cpp): on curved shapes with facets beside
// them, no chart folds; each keeps twice the bounds (density within 2 x maxDensityDeviation, RMS,
// and three times that on each triangle; mean stretch within 1 + 2 x (maxStretch - 1)), the
// most a merge may take while the scene stays within its own; the scene keeps the atlas's
// promise (RMS density deviation 0.02, mean stretch 1.05); every triangle lies in one chart, and
// one thread gives what two do.
TEST(ChartMerge, MergedChartsKeepTheBoundsAtAnyThreadCount) {
  auto charts = [](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    GltfBuilder b;
    b.addNode({{"mesh", b.addMesh({uvSphere(0.5, 24, 12, true)})}});
    b.addNode({{"mesh", b.addMesh({cylinder(0.3, 1.0, 10)})}, {"translation", {2, 0, 0}}});
    b.addNode(
        {{"mesh", b.addMesh({helixRamp(1.0, 24, 0.5, 1.0, 0.3)})}, {"translation", {0, 0, 3}}});
    const Scene scene = loadBuilt(b, "chart_merge");
    UnwrapOptions o;
    o.texelsPerUnit = 64.0f;
    return std::make_pair(scene, unwrap(scene, o));
  };
  const auto [scene, one] = charts(1);
  const Charts two = charts(2).second;
  ASSERT_EQ(one.charts.size(), two.charts.size());
  EXPECT_EQ(one.chartOfTriangle, two.chartOfTriangle);
  const UnwrapOptions o;
  const double maxDeviation = 2.0 * o.maxDensityDeviation;
  const double maxStretch = 1.0 + 2.0 * (o.maxStretch - 1.0);
  double sceneArea = 0.0, sceneStretch = 0.0, sceneDeviationSq = 0.0;
  for (std::size_t c = 0; c < one.charts.size(); ++c) {
    const Chart& chart = one.charts[c];
    EXPECT_EQ(chart.uvs, two.charts[c].uvs);
    double area = 0.0, stretch = 0.0, deviationSq = 0.0;
    for (std::size_t i = 0; i < chart.triangles.size(); ++i) {
      const std::uint32_t t = chart.triangles[i];
      EXPECT_EQ(one.chartOfTriangle[t], static_cast<std::int32_t>(c));
      const glm::dvec3 p[3] = {corner(scene, t, 0), corner(scene, t, 1), corner(scene, t, 2)};
      const glm::dvec2 q[3] = {glm::dvec2(chart.uvs[3 * i]), glm::dvec2(chart.uvs[3 * i + 1]),
                               glm::dvec2(chart.uvs[3 * i + 2])};
      EXPECT_GT(area2(q), 0.0) << "chart " << c << " folds";
      const Sigma sv = singularValues(p, q);
      const double deviation = std::sqrt(sv.max * sv.min) / 64.0 - 1.0;
      EXPECT_LE(std::abs(deviation), 3.0 * maxDeviation + 1e-4);
      const double a = area3(scene, t);
      area += a;
      stretch += a * sv.max / sv.min;
      deviationSq += a * deviation * deviation;
    }
    EXPECT_LE(stretch / area, maxStretch + 1e-4) << "chart " << c;
    EXPECT_LE(std::sqrt(deviationSq / area), maxDeviation + 1e-4) << "chart " << c;
    sceneArea += area;
    sceneStretch += stretch;
    sceneDeviationSq += deviationSq;
  }
  EXPECT_LE(sceneStretch / sceneArea, 1.05);
  EXPECT_LE(std::sqrt(sceneDeviationSq / sceneArea), 0.02);
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (!scene.triangleDegenerate[t]) {
      EXPECT_GE(one.chartOfTriangle[t], 0);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Charts span the primitives (and so the materials) of one object.

// The triangles of `m` that `keep` accepts (by triangle index), as a primitive of their own with
// its own vertices, in their order.
template <typename Keep>
MeshData subMesh(const MeshData& m, Keep keep, int material) {
  MeshData out;
  out.material = material;
  std::map<std::uint32_t, std::uint32_t> remap;
  for (std::size_t t = 0; 3 * t < m.indices.size(); ++t) {
    if (!keep(t)) continue;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = m.indices[3 * t + k];
      auto [it, fresh] = remap.emplace(v, static_cast<std::uint32_t>(out.positions.size()));
      if (fresh) {
        out.positions.push_back(m.positions[v]);
        if (!m.normals.empty()) out.normals.push_back(m.normals[v]);
      }
      out.indices.push_back(it->second);
    }
  }
  return out;
}

// Each chart as the set of its triangles' centroids (rounded to 1e-4 m): charts of scenes whose
// primitives cut the same triangles differently compare equal when they group them alike.
std::set<std::set<std::array<long long, 3>>> chartsByPosition(const Scene& scene,
                                                              const Charts& charts) {
  std::set<std::set<std::array<long long, 3>>> out;
  for (const Chart& c : charts.charts) {
    std::set<std::array<long long, 3>> tris;
    for (std::uint32_t t : c.triangles) {
      const glm::dvec3 m = (corner(scene, t, 0) + corner(scene, t, 1) + corner(scene, t, 2)) / 3.0;
      tris.insert({std::llround(m.x * 1e4), std::llround(m.y * 1e4), std::llround(m.z * 1e4)});
    }
    out.insert(tris);
  }
  return out;
}

// A floor of two coplanar primitives with two materials, sharing an edge (each with its own
// vertices there): one chart, its UVs continuous across the edge after packing.
TEST_P(UnwrapModes, FloorOfTwoMaterialsIsOneChart) {
  GltfBuilder b;
  const int red = b.addMaterial({{"name", "red"}});
  const int grey = b.addMaterial({{"name", "grey"}});
  const MeshData quads = twoQuads(true);
  b.addNode({{"mesh", b.addMesh({subMesh(
                                     quads, [](std::size_t t) { return t < 2; }, red),
                                 subMesh(
                                     quads, [](std::size_t t) { return t >= 2; }, grey)})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.instances.size(), 2u);
  ASSERT_EQ(scene.triangles.size(), 4u);
  ASSERT_NE(scene.triangleMaterial[0], scene.triangleMaterial[3]);
  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = 16.0f;
  const Charts charts = unwrap(scene, o);
  expectPartition(scene, charts);
  ASSERT_EQ(charts.charts.size(), 1u);
  EXPECT_EQ(charts.charts[0].triangles.size(), 4u);
  const Atlas atlas = pack(scene, charts, PackOptions{});
  int across = 0;
  for (std::uint32_t t = 0; t < 4; ++t)
    for (std::uint32_t u = 0; u < 4; ++u)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          if (t / 2 == u / 2 ||
              scene.positions[scene.triangles[t][i]] != scene.positions[scene.triangles[u][j]])
            continue;
          EXPECT_EQ(atlas.uvs.cornerUVs[3 * t + i], atlas.uvs.cornerUVs[3 * u + j]);
          ++across;
        }
  EXPECT_GE(across, 4);  // both ends of the shared edge, seen from both primitives
  // Two separate nodes are two objects: their quads stay two charts.
  GltfBuilder apart;
  apart.addNode({{"mesh", apart.addMesh({subMesh(
                              quads, [](std::size_t t) { return t < 2; }, -1)})}});
  apart.addNode({{"mesh", apart.addMesh({subMesh(
                              quads, [](std::size_t t) { return t >= 2; }, -1)})}});
  EXPECT_EQ(unwrap(loadBuilt(apart), o).charts.size(), 2u);
}

// An open cylinder (32 segments) with two materials down its side (the first 16 segments one,
// the rest the other: two primitives) gets the same charts as with one.
TEST_P(UnwrapModes, CylinderOfTwoMaterialsHasTheChartsOfOne) {
  const MeshData side = cylinder(0.5, 1.0, 32);
  GltfBuilder one;
  one.addNode({{"mesh", one.addMesh({side})}});
  GltfBuilder two;
  const int red = two.addMaterial({{"name", "red"}});
  const int grey = two.addMaterial({{"name", "grey"}});
  two.addNode({{"mesh", two.addMesh({subMesh(
                                         side, [](std::size_t t) { return t < 32; }, red),
                                     subMesh(
                                         side, [](std::size_t t) { return t >= 32; }, grey)})}});
  const Scene a = loadBuilt(one), c = loadBuilt(two);
  ASSERT_EQ(c.instances.size(), 2u);
  ASSERT_EQ(a.triangles.size(), c.triangles.size());
  UnwrapOptions o;
  o.mode = GetParam();
  o.texelsPerUnit = 64.0f;
  const Charts ca = unwrap(a, o), cc = unwrap(c, o);
  expectPartition(c, cc);
  EXPECT_EQ(ca.charts.size(), cc.charts.size());
  EXPECT_EQ(chartsByPosition(a, ca), chartsByPosition(c, cc));
  EXPECT_LT(cc.charts.size(), 8u);  // not one per facet
}

INSTANTIATE_TEST_SUITE_P(Unwrap, UnwrapModes,
                         ::testing::Values(UnwrapMode::Axis, UnwrapMode::Charts), ModeParamName());

}  // namespace
}  // namespace lightbake::test

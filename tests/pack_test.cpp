// pack (after unwrap) on scenes built in code and on the bundled example. The atlas is checked
// here from the final UVs alone: every triangle is rasterized again with an independent
// conservative coverage test, and overlap, padding, page limits, density and stretch are worked
// out from that and from the 3D positions, then compared with measureAtlas.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/pack.h>
#include <lightbake/scene.h>
#include <lightbake/unwrap.h>
#include <tbb/task_arena.h>
#include <glm/gtc/quaternion.hpp>

#include "geometry/convex_hull.h"
#include "geometry/coverage.h"
#include "pack/bitmap.h"
#include "pack/pack_internal.h"
#include "pack/page_masks.h"
#include "pack/placement_search.h"
#include "pack/shape.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Helpers.

bool isPow2(int n) {
  return n > 0 && (n & (n - 1)) == 0;
}

// Texels (x, y) whose square [x, x+1] x [y, y+1] and the triangle overlap by more than kTouch
// texels along each of the five separating axes (x, y, the three edge normals): touching along
// a texel line does not count. Written apart from src/raster/coverage.h on purpose.
template <typename Visit>
void coveredTexels(const glm::dvec2 q[3], int width, int height, Visit visit) {
  constexpr double kTouch = 1e-3;
  const double cross =
      (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (q[1].y - q[0].y);
  if (!(std::abs(cross) > 0)) return;
  glm::dvec2 axes[3];
  for (int e = 0; e < 3; ++e) {
    const glm::dvec2 d = q[(e + 1) % 3] - q[e];
    axes[e] = glm::dvec2(-d.y, d.x) / glm::length(d);
  }
  const glm::dvec2 lo = glm::min(q[0], glm::min(q[1], q[2]));
  const glm::dvec2 hi = glm::max(q[0], glm::max(q[1], q[2]));
  const int x0 = std::max(0, static_cast<int>(std::floor(lo.x)));
  const int y0 = std::max(0, static_cast<int>(std::floor(lo.y)));
  const int x1 = std::min(width - 1, static_cast<int>(std::floor(hi.x)));
  const int y1 = std::min(height - 1, static_cast<int>(std::floor(hi.y)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      if (std::min(hi.x, x + 1.0) - std::max(lo.x, double(x)) <= kTouch) continue;
      if (std::min(hi.y, y + 1.0) - std::max(lo.y, double(y)) <= kTouch) continue;
      bool separated = false;
      for (int e = 0; e < 3 && !separated; ++e) {
        double tLo = INFINITY, tHi = -INFINITY, bLo = INFINITY, bHi = -INFINITY;
        for (int k = 0; k < 3; ++k) {
          tLo = std::min(tLo, glm::dot(axes[e], q[k]));
          tHi = std::max(tHi, glm::dot(axes[e], q[k]));
        }
        for (int c = 0; c < 4; ++c) {
          const double v = glm::dot(axes[e], glm::dvec2(x + (c & 1), y + (c >> 1)));
          bLo = std::min(bLo, v);
          bHi = std::max(bHi, v);
        }
        separated = std::min(tHi, bHi) - std::max(tLo, bLo) <= kTouch;
      }
      if (!separated) visit(x, y);
    }
}

struct TexelReport {
  long long covered = 0;            // texels covered by some chart
  long long overlapping = 0;        // texels covered by two or more charts
  long long paddingViolations = 0;  // texels with another chart's texel within the padding
  long long uvsOutside = 0;         // corner UVs outside [0,1]
  long long outsidePage = 0;        // triangles whose texels reach past the page
  long long sharedPages = 0;        // pages holding more than one chart
};

TexelReport checkTexels(const Scene& scene, const Atlas& atlas, int padding) {
  TexelReport r;
  const std::size_t n = scene.triangles.size();
  for (const glm::vec2& uv : atlas.uvs.cornerUVs)
    if (!(uv.x >= 0 && uv.x <= 1 && uv.y >= 0 && uv.y <= 1)) ++r.uvsOutside;
  for (std::size_t p = 0; p < atlas.pages.size(); ++p) {
    const int w = atlas.pages[p].width, h = atlas.pages[p].height;
    std::vector<std::int32_t> owner(static_cast<std::size_t>(w) * h, -1);
    std::vector<std::uint8_t> multiple(owner.size(), 0);
    std::set<std::int32_t> chartsHere;
    for (std::uint32_t t = 0; t < n; ++t) {
      const std::int32_t chart = atlas.charts.chartOfTriangle[t];
      if (chart < 0 || pageOf(atlas, t) != static_cast<int>(p)) continue;
      chartsHere.insert(chart);
      glm::dvec2 q[3];
      atlasTexels(atlas, t, q);
      for (const glm::dvec2& c : q)
        if (c.x < -1e-6 || c.y < -1e-6 || c.x > w + 1e-6 || c.y > h + 1e-6) {
          ++r.outsidePage;
          break;
        }
      coveredTexels(q, w, h, [&](int x, int y) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        if (owner[i] < 0)
          owner[i] = chart;
        else if (owner[i] != chart)
          multiple[i] = 1;
      });
    }
    r.sharedPages += chartsHere.size() > 1;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        if (owner[i] < 0) continue;
        ++r.covered;
        r.overlapping += multiple[i];
        bool near = multiple[i] != 0;
        for (int yy = std::max(0, y - padding); yy <= std::min(h - 1, y + padding) && !near; ++yy)
          for (int xx = std::max(0, x - padding); xx <= std::min(w - 1, x + padding) && !near;
               ++xx) {
            const std::size_t j = static_cast<std::size_t>(yy) * w + xx;
            near = owner[j] >= 0 && (owner[j] != owner[i] || multiple[j]);
          }
        r.paddingViolations += near;
      }
  }
  return r;
}

// The atlas is consistent with itself: one placement per chart, every chart's triangles on its
// page, chartOfTriangle matching the chart lists, every good triangle in exactly one chart, and
// the final UVs equal to the chart's UVs moved (and maybe turned) as ChartPlacement documents.
void expectConsistentAtlas(const Scene& scene, const Atlas& atlas) {
  const std::size_t n = scene.triangles.size();
  ASSERT_EQ(atlas.uvs.cornerUVs.size(), 3 * n);
  ASSERT_EQ(atlas.uvs.trianglePage.size(), n);
  ASSERT_EQ(atlas.charts.chartOfTriangle.size(), n);
  ASSERT_EQ(atlas.placements.size(), atlas.charts.charts.size());
  ASSERT_FALSE(atlas.pages.empty());
  std::vector<int> seen(n, 0);
  for (std::size_t c = 0; c < atlas.charts.charts.size(); ++c) {
    const Chart& chart = atlas.charts.charts[c];
    const ChartPlacement& pl = atlas.placements[c];
    ASSERT_GE(pl.page, 0);
    ASSERT_LT(static_cast<std::size_t>(pl.page), atlas.pages.size());
    const PageSize& page = atlas.pages[static_cast<std::size_t>(pl.page)];
    ASSERT_EQ(chart.uvs.size(), 3 * chart.triangles.size());
    double width = NAN;  // the turned chart's w, the same for all its corners
    for (std::size_t i = 0; i < chart.triangles.size(); ++i) {
      const std::uint32_t t = chart.triangles[i];
      ++seen[t];
      EXPECT_EQ(atlas.charts.chartOfTriangle[t], static_cast<std::int32_t>(c));
      EXPECT_EQ(atlas.uvs.trianglePage[t], pl.page) << "triangle " << t;
      for (int k = 0; k < 3; ++k) {
        const glm::dvec2 uv(chart.uvs[3 * i + k]);
        const glm::dvec2 texel =
            glm::dvec2(atlas.uvs.cornerUVs[3 * t + k]) * glm::dvec2(page.width, page.height) -
            glm::dvec2(pl.offset);
        if (!pl.rotated) {
          EXPECT_NEAR(texel.x, uv.x, 1e-3) << "chart " << c << " triangle " << t;
          EXPECT_NEAR(texel.y, uv.y, 1e-3) << "chart " << c << " triangle " << t;
        } else {
          EXPECT_NEAR(texel.x, uv.y, 1e-3) << "chart " << c << " triangle " << t;
          const double w = texel.y + uv.x;
          if (std::isnan(width)) width = w;
          EXPECT_NEAR(w, width, 1e-3) << "chart " << c << " triangle " << t;
          EXPECT_NEAR(w, std::round(w), 1e-3) << "chart " << c;
        }
      }
    }
  }
  for (std::size_t t = 0; t < n; ++t) {
    if (scene.triangleDegenerate[t]) {
      EXPECT_EQ(seen[t], 0) << "degenerate triangle " << t;
      EXPECT_EQ(atlas.charts.chartOfTriangle[t], -1) << "degenerate triangle " << t;
    } else {
      EXPECT_EQ(seen[t], 1) << "triangle " << t;
    }
  }
}

// Everything that must hold for any atlas: consistent, inside its pages, inside the page
// limits, no overlap, the padding kept, and measureAtlas saying the same.
void expectCleanAtlas(const Scene& scene, const Atlas& atlas, const PackOptions& o) {
  expectConsistentAtlas(scene, atlas);
  EXPECT_LE(static_cast<int>(atlas.pages.size()), o.maxPages);
  for (const PageSize& p : atlas.pages) {
    EXPECT_GE(p.width, 1);
    EXPECT_GE(p.height, 1);
    EXPECT_LE(p.width, o.maxSize);
    EXPECT_LE(p.height, o.maxSize);
    if (o.pow2) {
      EXPECT_TRUE(isPow2(p.width)) << p.width << " x " << p.height;
      EXPECT_TRUE(isPow2(p.height)) << p.width << " x " << p.height;
    }
  }
  const TexelReport r = checkTexels(scene, atlas, o.padding);
  EXPECT_GT(r.covered, 0);
  EXPECT_EQ(r.uvsOutside, 0);
  EXPECT_EQ(r.outsidePage, 0);
  EXPECT_EQ(r.overlapping, 0);
  EXPECT_EQ(r.paddingViolations, 0) << "padding " << o.padding;
  const AtlasStats s = measureAtlas(scene, atlas, o.padding);
  EXPECT_EQ(s.overlappingTexels, 0);
  EXPECT_EQ(s.paddingViolations, 0) << "padding " << o.padding;
  EXPECT_EQ(s.uvsOutside, 0);
  EXPECT_EQ(s.pages, atlas.pages.size());
  EXPECT_EQ(s.charts, atlas.charts.charts.size());
}

// Area-weighted density (texels per metre, per texelScale 1) and stretch over the final UVs.
struct Figures {
  double densityMean = 0, densityCV = 0, stretchMean = 0, stretchMax = 0, minDensity = INFINITY,
         maxDensity = 0;
};
Figures measure(const Scene& scene, const Atlas& atlas) {
  Figures f;
  double area = 0, sum = 0, sq = 0, stretch = 0;
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const glm::dvec3 p[3] = {corner(scene, t, 0), corner(scene, t, 1), corner(scene, t, 2)};
    glm::dvec2 q[3];
    atlasTexels(atlas, t, q);
    const double a = area3(scene, t);
    const double d =
        std::sqrt(area2(q) / a) / scene.instances[scene.triangleInstance[t]].texelScale;
    const Sigma s = singularValues(p, q);
    area += a;
    sum += a * d;
    sq += a * d * d;
    stretch += a * s.max / s.min;
    f.stretchMax = std::max(f.stretchMax, s.max / s.min);
    f.minDensity = std::min(f.minDensity, d);
    f.maxDensity = std::max(f.maxDensity, d);
  }
  f.densityMean = sum / area;
  f.densityCV = std::sqrt(std::max(0.0, sq / area - f.densityMean * f.densityMean)) / f.densityMean;
  f.stretchMean = stretch / area;
  return f;
}

Atlas unwrapAndPack(const Scene& scene, UnwrapMode mode, float T, const PackOptions& po) {
  UnwrapOptions uo;
  uo.mode = mode;
  uo.texelsPerUnit = T;
  return pack(scene, unwrap(scene, uo), po);
}

// ---------------------------------------------------------------------------------------------
// Scenes.

// Uniform in [0, 1) from the raw mt19937 output (its sequence is fixed by the standard, unlike
// the distributions').
double uniform(std::mt19937& rng) {
  return (rng() >> 8) * (1.0 / 16777216.0);
}

// `count` separate quads, each of random sides (0.1 to 1.5 m) and random orientation, on a grid
// 2 m apart: many charts of many shapes.
MeshData randomQuads(int count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  MeshData m;
  for (int i = 0; i < count; ++i) {
    const double a = 0.1 + 1.4 * uniform(rng), b = 0.1 + 1.4 * uniform(rng);
    // A random rotation: a uniformly random unit quaternion (Shoemake).
    const double u1 = uniform(rng), u2 = 2 * kPi * uniform(rng), u3 = 2 * kPi * uniform(rng);
    const glm::dquat rot(std::sqrt(u1) * std::cos(u3), std::sqrt(1 - u1) * std::sin(u2),
                         std::sqrt(1 - u1) * std::cos(u2), std::sqrt(u1) * std::sin(u3));
    const glm::dvec3 centre(2.0 * (i % 20), 0.0, 2.0 * (i / 20));
    const glm::dvec3 n = rot * glm::dvec3(0, 1, 0);
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (glm::dvec2 c :
         {glm::dvec2(-1, 1), glm::dvec2(1, 1), glm::dvec2(1, -1), glm::dvec2(-1, -1)}) {
      m.positions.push_back(glm::vec3(centre + rot * glm::dvec3(0.5 * a * c.x, 0, 0.5 * b * c.y)));
      m.normals.push_back(glm::vec3(n));
    }
    for (std::uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + k);
  }
  return m;
}

// Two hundred random quads, two cubes (one turned) and a helix: the many-chart scene.
Scene manyChartsScene() {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({randomQuads(200, 20240611u)}, "quads")}});
  const int cube = b.addMesh({makeCube(0.5f)}, "cube");
  b.addNode({{"mesh", cube}, {"translation", {-3.0, 0.0, 0.0}}});
  b.addNode(
      {{"mesh", cube}, {"translation", {-3.0, 0.0, 4.0}}, {"rotation", {0.2, 0.3, 0.1, 0.927362}}});
  b.addNode({{"mesh", b.addMesh({helixRamp(1.5, 32, 1.0, 2.0, 0.2)}, "helix")},
             {"translation", {0.0, 5.0, 0.0}}});
  return loadBuilt(b);
}

class PackModes : public ::testing::TestWithParam<UnwrapMode> {};

// ---------------------------------------------------------------------------------------------
// A 100 m x 1 m strip of 100 quads at 32 texels/m (3200 x 32 texels) with pages of at most 256:
// it is split, every piece fits a page, the density is untouched, and the pages follow pow2.

TEST_P(PackModes, LargeSurfaceIsSplitToFit) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({gridPlane(100, 1, 1.0f)})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.triangles.size(), 200u);
  const float T = 32.0f;
  UnwrapOptions uo;
  uo.mode = GetParam();
  uo.texelsPerUnit = T;
  const Charts charts = unwrap(scene, uo);
  ASSERT_EQ(charts.charts.size(), 1u);  // one surface: one chart before packing

  for (bool pow2 : {true, false}) {
    SCOPED_TRACE(pow2 ? "pow2" : "no pow2");
    PackOptions po;
    po.pow2 = pow2;
    po.maxSize = pow2 ? 256 : 200;
    const Atlas atlas = pack(scene, charts, po);
    expectCleanAtlas(scene, atlas, po);
    EXPECT_TRUE(atlas.warnings.empty());
    // 3200 texels long: at least 3200 / maxSize pieces.
    EXPECT_GE(atlas.charts.charts.size(), static_cast<std::size_t>(3200 / po.maxSize));
    for (const Chart& c : atlas.charts.charts) {
      glm::dvec2 lo(INFINITY), hi(-INFINITY);
      for (const glm::vec2& uv : c.uvs) {
        lo = glm::min(lo, glm::dvec2(uv));
        hi = glm::max(hi, glm::dvec2(uv));
      }
      EXPECT_LE(hi.x - lo.x, po.maxSize);
      EXPECT_LE(hi.y - lo.y, po.maxSize);
    }
    // The full density everywhere: nothing was scaled to fit.
    for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
      glm::dvec2 q[3];
      atlasTexels(atlas, t, q);
      EXPECT_NEAR(std::sqrt(area2(q) / area3(scene, t)), T, 1e-3 * T) << "triangle " << t;
    }
    const Figures f = measure(scene, atlas);
    EXPECT_NEAR(f.stretchMax, 1.0, 1e-3);
    if (!pow2) {
      bool anyNonPow2 = false;
      for (const PageSize& p : atlas.pages) anyNonPow2 |= !isPow2(p.width) || !isPow2(p.height);
      EXPECT_TRUE(anyNonPow2) << "pages of at most 200 texels, cropped to what they hold";
    }
  }
}

// One 100 m x 1 m quad (two triangles): a triangle cannot be cut, so it is scaled down to fit,
// with a warning, and the atlas stays within its limits.
TEST(PackTest, HugeTriangleIsScaledDownWithAWarning) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({gridPlane(1, 1, 1.0f)})}, {"scale", {100.0, 1.0, 1.0}}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.maxSize = 256;
  const Atlas atlas = unwrapAndPack(scene, UnwrapMode::Charts, 32.0f, po);
  expectCleanAtlas(scene, atlas, po);
  EXPECT_FALSE(atlas.warnings.empty());
  const Figures f = measure(scene, atlas);
  // 3200 texels long: scaled to at most 256, that is at most 2.56 texels per metre, and no
  // further than needed.
  EXPECT_LE(f.maxDensity, 32.0 * 256.0 / 3200.0 * (1 + 1e-3));
  EXPECT_GE(f.minDensity, 0.95 * 32.0 * 256.0 / 3200.0);
  EXPECT_LE(f.densityCV, 1e-3);
  EXPECT_NEAR(f.stretchMax, 1.0, 1e-3);
}

// Densities whose charts pass 2^31 texels: they once wrapped around the int conversion to 1
// texel per chart, silently. Such a chart is scaled down to a page like any other too large, and
// one past any float grid is an error.
TEST(PackTest, DensityBeyondIntRangeIsScaledDownNotWrapped) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({gridPlane(1, 1, 1.0f)})}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.maxSize = 256;
  for (float density : {2.2e9f, 1e12f}) {
    const Atlas atlas = unwrapAndPack(scene, UnwrapMode::Charts, density, po);
    expectCleanAtlas(scene, atlas, po);
    EXPECT_FALSE(atlas.warnings.empty()) << density;
    const Figures f = measure(scene, atlas);
    // The 1 m square fills the 256-texel page, less padding: about 250 texels per metre.
    EXPECT_GE(f.minDensity, 200.0) << density;
    EXPECT_LE(f.maxDensity, 256.0) << density;
  }
  UnwrapOptions uo;
  uo.texelsPerUnit = 1e31f;
  EXPECT_THROW(unwrap(scene, uo), Error);
}

// ---------------------------------------------------------------------------------------------
// Many charts: no texel shared, the padding kept, for several paddings, with and without turns,
// over several pages; measureAtlas agrees.

// A chart that fills its page (a square of 64.0005 texels at 32 texels/m on a 64-texel page, no
// padding: the last 0.0005 texel is below the coverage tolerance, so the footprint is 64 wide)
// touches both sides: its UVs must still lie in [0,1].
TEST_P(PackModes, ChartFlushWithThePageStaysInside) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({gridPlane(4, 4, 0.5f * 64.0005f / 64.0f)})}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.maxSize = 64;
  po.padding = 0;
  const Atlas atlas = unwrapAndPack(scene, GetParam(), 32.0f, po);
  ASSERT_EQ(atlas.pages.size(), 1u);
  EXPECT_EQ(atlas.pages[0].width, 64);
  EXPECT_EQ(atlas.pages[0].height, 64);
  for (const glm::vec2& uv : atlas.uvs.cornerUVs) {
    EXPECT_GE(uv.x, 0.0f);
    EXPECT_LE(uv.x, 1.0f);
    EXPECT_GE(uv.y, 0.0f);
    EXPECT_LE(uv.y, 1.0f);
  }
  expectCleanAtlas(scene, atlas, po);
}

// A sliver 20 um high and 1 m long (0.0013 texel high at 64 texels/m) keeps a UV triangle with
// area: chart UVs are kept at the float resolution of the page, not rounded coarser.
TEST_P(PackModes, SliverKeepsUVArea) {
  MeshData sliver;
  const glm::vec3 o(0.5f, 0.0f, 0.5f);
  sliver.positions = {o, o + glm::vec3(1.0f, 0.0f, 0.0f), o + glm::vec3(0.5f, 0.0f, -2e-5f),
                      o + glm::vec3(0.0f, 0.0f, -1.0f)};
  sliver.indices = {0, 1, 2, 0, 2, 3};
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({sliver})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.stats.degenerateTriangles, 0u);
  const Atlas atlas = unwrapAndPack(scene, GetParam(), 64.0f, PackOptions{});
  const AtlasStats stats = measureAtlas(scene, atlas, 2);
  EXPECT_EQ(stats.degenerateUVs, 0);
  EXPECT_EQ(stats.uvsOutside, 0);
}

TEST_P(PackModes, NoOverlapAndPaddingKept) {
  const Scene scene = manyChartsScene();
  for (int padding : {0, 1, 2, 4})
    for (bool rotate : {true, false}) {
      SCOPED_TRACE("padding " + std::to_string(padding) + (rotate ? " rotate" : " no rotate"));
      PackOptions po;
      po.padding = padding;
      po.rotate = rotate;
      po.maxSize = 128;
      const Atlas atlas = unwrapAndPack(scene, GetParam(), 16.0f, po);
      expectCleanAtlas(scene, atlas, po);
      EXPECT_GE(atlas.charts.charts.size(), 200u + 12u);
      EXPECT_GE(atlas.pages.size(), 2u);  // about 43000 texels of charts
      // The check means something: charts do share pages, so they sit close together.
      const TexelReport r = checkTexels(scene, atlas, padding);
      EXPECT_GE(r.sharedPages, 1);
      // With padding p, charts sit p texels apart somewhere: the packer is tight, so the same
      // atlas violates a padding of p + 1.
      const TexelReport wider = checkTexels(scene, atlas, padding + 1);
      EXPECT_GT(wider.paddingViolations, 0);
      // measureAtlas (separable window minima and maxima) counts what the plain window scan
      // counts.
      EXPECT_EQ(measureAtlas(scene, atlas, padding + 1).paddingViolations, wider.paddingViolations);
    }
}

// Pages whose sizes are not powers of two (cropped with --no-pow2): their final UVs, floats in
// [0, 1], are a rounding away from the packed texel positions, and the footprint the packer
// tested must still hold every texel they cover (footprintEps allows for the rounding).
TEST(PackTest, FootprintHoldsTheCoverageOfRoundedUVs) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> corner(0.0f, 12.0f);
  std::uniform_int_distribution<int> jitter(-1, 1);
  // UVs on the packer's quantization grid (2^-12 texel, as for 3000 pages), many within a few
  // steps of texel lines: there the kCoverageEps test is close to flipping.
  auto onGrid = [&](float v) {
    const float line = std::round(v);
    const float near = line + static_cast<float>(jitter(rng) * 4 + jitter(rng)) / 4096.0f;
    return std::abs(v - line) < 0.1f ? near : std::round(v * 4096.0f) / 4096.0f;
  };
  // The most a final UV is off per axis on a page of 3000 texels (see footprintEps), in texels.
  constexpr int kPage = 3000;
  const auto kShift = static_cast<float>(1.25 * std::ldexp(1.0, -23) * kPage);
  int flipped = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    glm::vec2 uv[3];
    for (glm::vec2& p : uv) p = glm::vec2(onGrid(corner(rng)), onGrid(corner(rng)));
    std::set<std::pair<int, int>> footprint, plain;
    forEachCoveredTexel(
        uv, 16, 16,
        [&](int x, int y) {
          footprint.insert({x, y});
        },
        footprintEps(kPage));
    forEachCoveredTexel(uv, 16, 16, [&](int x, int y) { plain.insert({x, y}); });
    glm::vec2 moved[3];
    for (int k = 0; k < 3; ++k) moved[k] = uv[k] + glm::vec2(jitter(rng), jitter(rng)) * kShift;
    std::set<std::pair<int, int>> after;
    forEachCoveredTexel(moved, 16, 16, [&](int x, int y) { after.insert({x, y}); });
    for (const auto& texel : after)
      ASSERT_TRUE(footprint.count(texel))
          << "trial " << trial << ": texel " << texel.first << "," << texel.second;
    flipped += after != plain;
  }
  // The check means something: shifts this small do change the plain coverage.
  EXPECT_GT(flipped, 0);
}

// ---------------------------------------------------------------------------------------------
// The helix that overlaps itself in axis projection: after packing no texel is shared, and every
// triangle has a chart.

TEST_P(PackModes, SelfOverlappingHelixHasNoSharedTexels) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({helixRamp(1.5, 32, 1.0, 2.0, 0.2)})}});
  const Scene scene = loadBuilt(b);
  for (int padding : {0, 2}) {
    PackOptions po;
    po.padding = padding;
    const Atlas atlas = unwrapAndPack(scene, GetParam(), 32.0f, po);
    expectCleanAtlas(scene, atlas, po);
    for (std::size_t t = 0; t < scene.triangles.size(); ++t)
      EXPECT_GE(atlas.charts.chartOfTriangle[t], 0) << "triangle " << t;
    if (GetParam() == UnwrapMode::Axis) {
      EXPECT_GE(atlas.charts.charts.size(), 2u);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Curved meshes in charts mode: LSCM charts that are even in density, nearly free of stretch,
// and large (curved regions grow into charts rather than falling apart into triangles).

class PackCurved : public ::testing::TestWithParam<std::string> {};

MeshData curvedMesh(const std::string& name) {
  if (name == "Sphere") return uvSphere(1.0, 32, 16);
  if (name == "StaggeredSphere") return uvSphere(1.0, 32, 16, true);
  return cylinder(1.0, 2.0, 32);
}

TEST_P(PackCurved, EvenDensityLittleStretchLargeCharts) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({curvedMesh(GetParam())})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.stats.degenerateTriangles, 0u);
  // The premise: outward-facing (away from the centre, or from the axis for the cylinder).
  const bool sphere = GetParam() != "Cylinder";
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    const glm::dvec3 centroid = corner(scene, t, 0) + corner(scene, t, 1) + corner(scene, t, 2);
    const glm::dvec3 n = glm::cross(corner(scene, t, 1) - corner(scene, t, 0),
                                    corner(scene, t, 2) - corner(scene, t, 0));
    ASSERT_GT(glm::dot(n, centroid * glm::dvec3(1, sphere ? 1 : 0, 1)), 0) << "triangle " << t;
  }
  const float T = 64.0f;
  PackOptions po;
  const Atlas atlas = unwrapAndPack(scene, UnwrapMode::Charts, T, po);
  expectCleanAtlas(scene, atlas, po);
  const Figures f = measure(scene, atlas);
  EXPECT_NEAR(f.densityMean, T, 0.02 * T);
  EXPECT_LE(f.densityCV, 0.02);
  EXPECT_LE(f.stretchMean, 1.05);
  std::size_t curved = 0;
  for (const Chart& ch : atlas.charts.charts) curved += !ch.planar;
  // Curved regions grow into charts: far fewer charts than faces.
  EXPECT_LT(atlas.charts.charts.size(), scene.triangles.size() / 4)
      << atlas.charts.charts.size() << " charts (" << curved << " curved) for "
      << scene.triangles.size() << " triangles";
  EXPECT_GT(curved, 0u);
  // Neighbouring pieces (of one grown region, then of neighbouring regions) are joined where
  // their union still passes the bounds: bisection alone left 19 charts on the sphere, 20 on the
  // staggered one and 4 on the cylinder (whose side unrolls in 2).
  const std::size_t most = GetParam() == "Cylinder" ? 2 : 11;
  EXPECT_LE(atlas.charts.charts.size(), most);
  // measureAtlas computes the same figures from the same UVs.
  const AtlasStats s = measureAtlas(scene, atlas, po.padding);
  EXPECT_NEAR(s.densityMean, f.densityMean, 1e-6 * T);
  EXPECT_NEAR(s.densityCV, f.densityCV, 1e-6);
  EXPECT_NEAR(s.stretchMean, f.stretchMean, 1e-6);
  EXPECT_NEAR(s.stretchMax, f.stretchMax, 1e-6);
  std::printf(
      "[          ] %s: %zu charts (%zu curved), density CV %.4f, stretch mean %.4f max %.4f\n",
      GetParam().c_str(), atlas.charts.charts.size(), curved, f.densityCV, f.stretchMean,
      f.stretchMax);
}

// UV spheres and cylinders are built of planar quads; the staggered sphere of lone triangles.
INSTANTIATE_TEST_SUITE_P(Pack, PackCurved,
                         ::testing::Values("Sphere", "StaggeredSphere", "Cylinder"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

// ---------------------------------------------------------------------------------------------
// The checker above finds what it should: two cube faces placed by hand 8 texels apart share
// 8 x 16 texels, and 2 texels apart they break a padding of 3 along one column each.

TEST(PackTest, TexelCheckFindsOverlapAndPadding) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f)})}});
  const Scene scene = loadBuilt(b);
  UnwrapOptions uo;
  uo.texelsPerUnit = 16.0f;
  Atlas atlas;
  atlas.charts = unwrap(scene, uo);
  ASSERT_EQ(atlas.charts.charts.size(), 6u);
  atlas.pages = {PageSize{128, 64}};
  atlas.uvs.cornerUVs.assign(3 * scene.triangles.size(), glm::vec2(0.0f));
  atlas.uvs.trianglePage.assign(scene.triangles.size(), 0);
  auto place = [&](std::size_t c, glm::ivec2 offset) {
    const Chart& chart = atlas.charts.charts[c];
    for (std::size_t i = 0; i < chart.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const glm::vec2 uv = chart.uvs[3 * i + k];
        ASSERT_TRUE(uv.x >= 0 && uv.x <= 16 && uv.y >= 0 && uv.y <= 16);
        atlas.uvs.cornerUVs[3 * chart.triangles[i] + k] =
            (glm::vec2(offset) + uv) / glm::vec2(128.0f, 64.0f);
      }
  };
  for (std::size_t c = 2; c < 6; ++c) place(c, glm::ivec2(20 * static_cast<int>(c) - 40, 40));
  place(0, {0, 0});
  place(1, {8, 0});
  TexelReport r = checkTexels(scene, atlas, 0);
  EXPECT_EQ(r.covered, 6 * 256 - 128);
  EXPECT_EQ(r.overlapping, 128);
  EXPECT_EQ(measureAtlas(scene, atlas, 0).overlappingTexels, 128);

  place(1, {18, 0});  // columns 16 and 17 empty
  for (int padding : {0, 1, 2, 3, 4}) {
    r = checkTexels(scene, atlas, padding);
    EXPECT_EQ(r.overlapping, 0);
    const long long want = padding <= 2 ? 0 : 2 * 16 * (padding - 2);
    EXPECT_EQ(r.paddingViolations, want) << "padding " << padding;
    EXPECT_EQ(measureAtlas(scene, atlas, padding).paddingViolations, want) << "padding " << padding;
  }
}

// ---------------------------------------------------------------------------------------------
// Bad options.

TEST(PackTest, BadOptionsAreErrors) {
  GltfBuilder b = makeQuadScene();
  const Scene scene = loadBuilt(b);
  const Charts charts = unwrap(scene, UnwrapOptions{});
  auto with = [](auto edit) {
    PackOptions o;
    edit(o);
    return o;
  };
  EXPECT_THROW(pack(scene, charts, with([](PackOptions& o) { o.maxSize = 4; })), Error);
  EXPECT_THROW(pack(scene, charts, with([](PackOptions& o) { o.maxSize = 0; })), Error);
  EXPECT_THROW(pack(scene, charts, with([](PackOptions& o) { o.maxSize = 1 << 20; })), Error);
  EXPECT_THROW(pack(scene, charts, with([](PackOptions& o) { o.padding = -1; })), Error);
  EXPECT_THROW(pack(scene, charts, with([](PackOptions& o) {
                      o.maxSize = 32;
                      o.padding = 8;
                    })),
               Error);
  EXPECT_THROW(pack(scene, charts, with([](PackOptions& o) { o.maxPages = 0; })), Error);
  // The controls: the smallest legal page, and the default options.
  EXPECT_NO_THROW(pack(scene, charts, with([](PackOptions& o) {
                         o.maxSize = 8;
                         o.padding = 1;
                       })));
  EXPECT_NO_THROW(pack(scene, charts, PackOptions{}));
}

// A 100 m x 100 m plane at 64 texels/m (6400^2 texels) cannot go into two 256^2 pages: the error
// names a density that would fit, and that density does fit.
TEST_P(PackModes, TooManyPagesNamesADensityThatFits) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({gridPlane(50, 50, 2.0f)})}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.maxSize = 256;
  po.maxPages = 2;
  // The density an error message suggests ("...; UnwrapOptions::texelsPerUnit X fits").
  auto suggestion = [](const std::string& message) -> double {
    std::smatch m;
    if (!std::regex_search(message, m,
                           std::regex(R"(; UnwrapOptions::texelsPerUnit ([0-9.eE+-]+) fits)")))
      return NAN;
    return std::stod(m[1].str());
  };
  UnwrapOptions uo;
  uo.mode = GetParam();
  uo.texelsPerUnit = 64.0f;
  std::string message;
  try {
    lightbake::unwrapAndPack(scene, uo, po);
    ADD_FAILURE() << "packing 6400^2 texels into 2 pages of 256^2 did not throw";
  } catch (const Error& e) {
    message = e.what();
  }
  SCOPED_TRACE(message);
  const double suggested = suggestion(message);
  ASSERT_TRUE(suggested > 0) << message;
  // Two pages hold 2 x 256^2 texels, so no density above 64 sqrt(2 x 256^2 / 6400^2) fits.
  EXPECT_LT(suggested, 64.0 * std::sqrt(2.0 * 256 * 256 / (6400.0 * 6400.0)));
  Atlas atlas;
  try {
    uo.texelsPerUnit = static_cast<float>(suggested);
    atlas = lightbake::unwrapAndPack(scene, uo, po);
  } catch (const Error& e) {
    ADD_FAILURE() << "the suggested density does not fit: " << e.what();
    // Were it to fail, a density below the one that failed should be named.
    EXPECT_LT(suggestion(e.what()), suggested) << e.what();
    return;
  }
  expectCleanAtlas(scene, atlas, po);
  EXPECT_LE(atlas.pages.size(), 2u);
  EXPECT_NEAR(measure(scene, atlas).densityMean, suggested, 1e-3 * suggested);
}

// A failed pack names only where to look (a guess from the charts' area); densityThatFits names
// a density at which unwrapping anew and packing fit, as a rerun at it would, and the error
// names the file.
TEST_P(PackModes, DensityThatFitsIsVerifiedByUnwrappingAgain) {
  GltfBuilder b;
  // Many small separate boxes: at a low density each keeps at least a texel and its padding, so
  // the charts do not shrink with the density as the estimate assumes.
  for (int i = 0; i < 10; ++i)
    b.addNode({{"mesh", b.addMesh({makeCube(0.2f, glm::vec3(i, 0.0f, 0.0f))})}});
  const Scene scene = loadBuilt(b, "boxes");
  PackOptions po;
  po.maxSize = 64;
  po.maxPages = 1;
  UnwrapOptions uo;
  uo.mode = GetParam();
  uo.texelsPerUnit = 64.0f;
  float estimate = 0.0f;
  try {
    pack(scene, unwrap(scene, uo), po);
    ADD_FAILURE() << "10 boxes at 64 texels per metre fit one page of 64^2";
  } catch (const PagesExceededError& e) {
    EXPECT_NE(std::string(e.what()).find("boxes"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind(e.problem, 0), 0u) << e.what();
    estimate = e.texelsPerUnit;
  }
  const float fits = densityThatFits(scene, uo, po, estimate > 0 ? estimate : 64.0f);
  ASSERT_GT(fits, 0.0f);
  EXPECT_LT(fits, 64.0f);
  UnwrapOptions rerun = uo;
  rerun.texelsPerUnit = fits;
  Atlas atlas;
  ASSERT_NO_THROW(atlas = pack(scene, unwrap(scene, rerun), po));
  EXPECT_EQ(atlas.pages.size(), 1u);
}

// The padding is checked against the page as it will be: --max-size 9 gives pages of 8 with
// pow2, too small for padding 2, and the message says what size would do.
TEST(Pack, PaddingIsCheckedAgainstThePowerOfTwoPage) {
  EXPECT_EQ(minimumMaxSize(2, true), 16);
  EXPECT_EQ(minimumMaxSize(2, false), 9);
  EXPECT_EQ(minimumMaxSize(1, true), 8);
  EXPECT_EQ(minimumMaxSize(0, false), 8);
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad()})}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.maxSize = 9;
  po.padding = 2;
  try {
    pack(scene, unwrap(scene, UnwrapOptions{}), po);
    ADD_FAILURE() << "padding 2 on pages of 8 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("16"), std::string::npos) << e.what();
  }
  po.pow2 = false;
  EXPECT_NO_THROW(pack(scene, unwrap(scene, UnwrapOptions{}), po));
}

// ---------------------------------------------------------------------------------------------
// The convex hull that orients charts (geometry/convex_hull.h).

TEST(ConvexHull, CounterClockwiseFromTheLowestXWithoutInteriorOrCollinearPoints) {
  // A 2 x 1 rectangle with its centre, an edge midpoint, and a corner twice.
  const std::vector<glm::dvec2> hull =
      convexHull({{2, 1}, {0, 0}, {1, 0.5}, {2, 0}, {1, 0}, {0, 1}, {2, 1}});
  const std::vector<glm::dvec2> expected{{0, 0}, {2, 0}, {2, 1}, {0, 1}};
  EXPECT_EQ(hull, expected);
}

TEST(ConvexHull, DegenerateInputs) {
  EXPECT_TRUE(convexHull({}).empty());
  EXPECT_EQ(convexHull({{1, 2}, {1, 2}}), (std::vector<glm::dvec2>{{1, 2}}));
  EXPECT_EQ(convexHull({{3, 0}, {1, 1}}), (std::vector<glm::dvec2>{{1, 1}, {3, 0}}));
  // Collinear: the two ends.
  EXPECT_EQ(convexHull({{2, 2}, {0, 0}, {1, 1}, {3, 3}}),
            (std::vector<glm::dvec2>{{0, 0}, {3, 3}}));
}

// Every point lies inside or on the hull, and the hull turns left at every vertex.
TEST(ConvexHull, HoldsRandomPointsAndIsStrictlyConvex) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coord(-10.0, 10.0);
  for (int round = 0; round < 20; ++round) {
    std::vector<glm::dvec2> points(50);
    for (glm::dvec2& p : points) p = glm::dvec2(coord(rng), coord(rng));
    const std::vector<glm::dvec2> hull = convexHull(points);
    ASSERT_GE(hull.size(), 3u);
    auto cross = [](glm::dvec2 o, glm::dvec2 a, glm::dvec2 b) {
      return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    };
    const std::size_t n = hull.size();
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_GT(cross(hull[i], hull[(i + 1) % n], hull[(i + 2) % n]), 0.0);
      for (const glm::dvec2& p : points) EXPECT_GE(cross(hull[i], hull[(i + 1) % n], p), -1e-9);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Pages sized to what they hold: nine separate 1 m quads at 90 texels per metre (charts of about
// 90 x 90 texels, 9 x 8100 = 72,900 texels of UV area) fit a 300 x 300 area with padding 2 (a
// 3 x 3 grid is 274 x 274). The only page is no larger than needed: with pow2 the smallest
// power-of-two page with room for that area (512 x 256; 256 x 256 has less area than the charts),
// without it at most 300 x 300 and within a few percent of the 3 x 3 grid, no more elongated
// than maxAspect; zero overlaps, zero padding violations, and the same bytes on one thread.

Scene nineQuadsScene() {
  GltfBuilder b;
  const int quad = b.addMesh({makeQuad(1.0f)}, "quad");
  for (int k = 0; k < 9; ++k)
    b.addNode({{"mesh", quad}, {"translation", {2.0 * (k % 3), 0.0, 2.0 * (k / 3)}}});
  return loadBuilt(b);
}

TEST_P(PackModes, SmallScenePageIsNoLargerThanNeeded) {
  const Scene scene = nineQuadsScene();
  for (bool pow2 : {true, false}) {
    SCOPED_TRACE(pow2 ? "pow2" : "no pow2");
    PackOptions po;
    po.pow2 = pow2;
    const Atlas atlas = unwrapAndPack(scene, GetParam(), 90.0f, po);
    expectCleanAtlas(scene, atlas, po);
    ASSERT_EQ(atlas.pages.size(), 1u);
    const PageSize page = atlas.pages[0];
    const long long area = static_cast<long long>(page.width) * page.height;
    const AtlasStats stats = measureAtlas(scene, atlas, po.padding);
    EXPECT_EQ(stats.overlappingTexels, 0);
    EXPECT_EQ(stats.paddingViolations, 0);
    EXPECT_NEAR(stats.utilization * area, 72900.0, 100.0);  // the charts' UV area
    EXPECT_LE(std::max(page.width, page.height), 2 * std::min(page.width, page.height));
    if (pow2) {
      EXPECT_EQ(area, 512 * 256) << page.width << " x " << page.height;
    } else {
      EXPECT_LE(page.width, 300);
      EXPECT_LE(page.height, 300);
      EXPECT_LE(area, 1.03 * 274 * 274) << page.width << " x " << page.height;
      EXPECT_GE(stats.utilization, 0.94);
    }
    Atlas one;
    tbb::task_arena oneThread(1);
    oneThread.execute([&] { one = unwrapAndPack(scene, GetParam(), 90.0f, po); });
    EXPECT_EQ(one.pages[0].width, page.width);
    EXPECT_EQ(one.pages[0].height, page.height);
    EXPECT_EQ(one.uvs.cornerUVs, atlas.uvs.cornerUVs);
  }
}

// maxAspect bounds the last page's shape: a strip of 12 quads in a row (charts of 64 x 64 at
// 64 texels per metre, one chart per quad) packs into a long page when allowed and into one no
// more elongated than asked otherwise; a maxAspect below 1 is an OptionsError.
TEST_P(PackModes, MaxAspectBoundsTheLastPage) {
  GltfBuilder b;
  const int quad = b.addMesh({makeQuad(1.0f)}, "quad");
  for (int k = 0; k < 12; ++k) b.addNode({{"mesh", quad}, {"translation", {2.0 * k, 0.0, 0.0}}});
  const Scene scene = loadBuilt(b);
  for (float aspect : {1.0f, 1.5f, 3.0f}) {
    SCOPED_TRACE("maxAspect " + std::to_string(aspect));
    PackOptions po;
    po.pow2 = false;
    po.maxAspect = aspect;
    const Atlas atlas = unwrapAndPack(scene, GetParam(), 64.0f, po);
    expectCleanAtlas(scene, atlas, po);
    ASSERT_EQ(atlas.pages.size(), 1u);
    const PageSize page = atlas.pages[0];
    EXPECT_LE(std::max(page.width, page.height), aspect * std::min(page.width, page.height) + 1);
    // At most a 4 x 4 grid of the 12 cells (charts with their padding) for the square; less
    // for the others.
    EXPECT_LE(static_cast<long long>(page.width) * page.height, 16 * 66 * 66);
  }
  PackOptions bad;
  bad.maxAspect = 0.5f;
  EXPECT_THROW(checkPackOptions(bad), OptionsError);
}

// A page's run masks, summaries and longest runs, as emptyPage writes them and occupy keeps
// them, against their definitions worked out texel by texel (page_masks.h): bit i of row y's
// level-k mask says the 2^k texels of row y from column i - padding on are free (columns and
// rows past the sides by up to the padding count as free), and is 0 where those texels would
// leave the span.
TEST(PackTest, PageMasksFollowTheirDefinition) {
  std::mt19937 rng(15);
  for (const glm::ivec3 size : {glm::ivec3(70, 9, 2), glm::ivec3(300, 40, 2),
                                glm::ivec3(131, 17, 5), glm::ivec3(520, 12, 0)}) {
    const int w = size.x, h = size.y, pad = size.z;
    packing::PageMasks page = packing::emptyPage(w, h, pad);
    std::vector<std::uint8_t> taken(static_cast<std::size_t>(w) * h, 0);
    auto check = [&](const char* when) {
      for (int y = -pad; y < h + pad; ++y) {
        auto free = [&](int x) {
          return x < -pad || x >= w + pad ? false
                 : x < 0 || x >= w || y < 0 || y >= h
                     ? true
                     : !taken[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)];
        };
        int longest = 0;
        for (int x = -pad, run = 0; x < w + pad; ++x)
          longest = std::max(longest, run = free(x) ? run + 1 : 0);
        ASSERT_EQ(page.longestAt(y), longest) << when << ", row " << y;
        for (int k = page.minLevel; k < page.levels; ++k) {
          const std::uint64_t* m = page.mask(y, k);
          for (int i = 0; i < 64 * page.words; ++i) {
            bool want = i + (1 << k) <= page.span;
            for (int d = 0; d < (1 << k) && want; ++d) want = free(i - pad + d);
            ASSERT_EQ(((m[i >> 6] >> (i & 63)) & 1) != 0, want)
                << when << ", row " << y << ", level " << k << ", bit " << i;
          }
          for (int j = 0; j < page.words; ++j)
            if (m[j]) {
              ASSERT_TRUE((page.summaryOf(y, k) >> (j >> page.groupShift)) & 1);
            }
        }
      }
    };
    check("empty");
    // Footprints dropped where their grown form meets nothing, as a search would put them.
    for (int n = 0; n < 40; ++n) {
      const int fw = 1 + static_cast<int>(rng() % 12), fh = 1 + static_cast<int>(rng() % 6);
      packing::Bitmap f(fw, fh);
      for (int y = 0; y < fh; ++y)
        for (int x = 0; x < fw; ++x)
          if (rng() % 4) f.set(x, y);
      if (fw > w || fh > h) continue;
      const glm::ivec2 at(static_cast<int>(rng() % (w - fw + 1)),
                          static_cast<int>(rng() % (h - fh + 1)));
      bool clear = true;
      for (int y = 0; y < fh && clear; ++y)
        for (int x = 0; x < fw && clear; ++x)
          if (f.get(x, y))
            for (int dy = -pad; dy <= pad && clear; ++dy)
              for (int dx = -pad; dx <= pad && clear; ++dx) {
                const int px = at.x + x + dx, py = at.y + y + dy;
                if (px >= 0 && px < w && py >= 0 && py < h &&
                    taken[static_cast<std::size_t>(py) * w + static_cast<std::size_t>(px)])
                  clear = false;
              }
      if (!clear) continue;
      packing::occupy(page, f, at, pad);
      for (int y = 0; y < fh; ++y)
        for (int x = 0; x < fw; ++x)
          if (f.get(x, y))
            taken[static_cast<std::size_t>(at.y + y) * w + static_cast<std::size_t>(at.x + x)] = 1;
    }
    long long freeCells = 0;
    for (std::uint8_t t : taken) freeCells += !t;
    EXPECT_EQ(page.freeCells, freeCells);
    check("filled");
  }
}

// The search, with its rectangle cache shared by every chart of the page as the packer has it,
// finds the lowest, then leftmost, place where the footprint's texels lie more than the padding
// from every texel taken: compact blobs, whose inner rectangles pass over rows, and sparse rings
// and combs, which the cache cannot rule out.
TEST(PackTest, PlacementSearchFindsTheLowestLeftmostFit) {
  std::mt19937 rng(7);
  for (const glm::ivec3 size : {glm::ivec3(150, 90, 2), glm::ivec3(700, 60, 2),
                                glm::ivec3(200, 80, 1), glm::ivec3(130, 70, 0)}) {
    const int w = size.x, h = size.y, pad = size.z;
    packing::Page page{packing::emptyPage(w, h, pad), packing::RectangleCache{}};
    // Texels within the padding of a taken one.
    std::vector<std::uint8_t> blocked(static_cast<std::size_t>(w) * h, 0);
    auto fitsAt = [&](const packing::Bitmap& f, int ax, int ay) {
      for (int y = 0; y < f.height; ++y)
        for (int x = 0; x < f.width; ++x)
          if (f.get(x, y) &&
              blocked[static_cast<std::size_t>(ay + y) * w + static_cast<std::size_t>(ax + x)])
            return false;
      return true;
    };
    int placed = 0, sparse = 0;
    for (int n = 0; n < 300; ++n) {
      const int kind = static_cast<int>(rng() % 3);
      const int fw = 2 + static_cast<int>(rng() % (kind == 0 ? 14 : 30)),
                fh = 2 + static_cast<int>(rng() % (kind == 0 ? 10 : 24));
      packing::Bitmap f(fw, fh);
      for (int y = 0; y < fh; ++y)
        for (int x = 0; x < fw; ++x) {
          const bool edge = x == 0 || y == 0 || x == fw - 1 || y == fh - 1;
          if (kind == 0 ? rng() % 8 != 0 : kind == 1 ? edge : (x % 4 == 0 || y == 0)) f.set(x, y);
        }
      const packing::Shape shape = packing::makeShape(f, pad, 0);
      sparse += kind != 0;
      packing::CandidateRows rows;
      if (shape.rectWidth > 0)
        rows = packing::CandidateRows{
            0, &page.rectangles.of(shape.rectWidth, shape.rectHeight, pad, h), shape.rectRow};
      packing::PlacementSearch search(page.masks, shape, pad, rows);
      glm::ivec2 at(-1, -1);
      bool found = false;
      while (!found && !search.exhausted()) found = search.test(at);
      glm::ivec2 want(-1, -1);
      for (int y = 0; y + fh <= h && want.x < 0; ++y)
        for (int x = 0; x + fw <= w && want.x < 0; ++x)
          if (fitsAt(f, x, y)) want = glm::ivec2(x, y);
      ASSERT_EQ(found, want.x >= 0) << "chart " << n << " on " << w << "x" << h;
      if (!found) continue;
      ASSERT_EQ(at, want) << "chart " << n << " on " << w << "x" << h;
      packing::occupy(page.masks, f, at, pad);
      ++placed;
      for (int y = 0; y < fh; ++y)
        for (int x = 0; x < fw; ++x)
          if (f.get(x, y))
            for (int dy = -pad; dy <= pad; ++dy)
              for (int dx = -pad; dx <= pad; ++dx) {
                const int px = at.x + x + dx, py = at.y + y + dy;
                if (px >= 0 && px < w && py >= 0 && py < h)
                  blocked[static_cast<std::size_t>(py) * w + static_cast<std::size_t>(px)] = 1;
              }
    }
    // The page filled up: later charts met the searches' failures, not an empty page.
    EXPECT_GT(placed, 20);
    EXPECT_LT(placed, 300);
    EXPECT_GT(sparse, 50);
  }
}

// A quarter turn takes texel (x, y) to (y, width - 1 - x), and only those.
TEST(PackTest, TurnedFootprintMovesEveryTexel) {
  std::mt19937 rng(3);
  for (const glm::ivec2 size :
       {glm::ivec2(1, 1), glm::ivec2(5, 70), glm::ivec2(130, 3), glm::ivec2(65, 66)}) {
    packing::Bitmap b(size.x, size.y);
    for (int y = 0; y < size.y; ++y)
      for (int x = 0; x < size.x; ++x)
        if (rng() % 3 == 0) b.set(x, y);
    const packing::Bitmap r = packing::rotated(b);
    ASSERT_EQ(r.width, size.y);
    ASSERT_EQ(r.height, size.x);
    for (int y = 0; y < r.height; ++y)
      for (int x = 0; x < r.width; ++x)
        ASSERT_EQ(r.get(x, y), b.get(size.x - 1 - y, x)) << x << ", " << y;
  }
}

// Two combs, charts made by hand at 1 texel per metre, each a 40 x 8 back with teeth 4 wide and
// 20 long: one with 4 teeth pointing up, at x = 0, 12, 24 and 36; the other with 3 teeth pointing
// down, at x = 6, 18 and 30. Interlocked, each tooth 2 texels (the padding) from its
// neighbours and from the other back, they take 40 x 38 texels, and without power-of-two pages
// that is the page. (A shape tested as solid rows, each from its first texel to its last, cannot
// take a neighbour between its teeth: the combs would need 40 x 58 or 82 x 28.)
TEST(PackTest, CombsInterlock) {
  MeshData mesh;
  auto rect = [&](float x0, float z0, float x1, float z1) {
    const auto first = static_cast<std::uint32_t>(mesh.positions.size());
    for (const glm::vec3& p :
         {glm::vec3(x0, 0, z0), glm::vec3(x0, 0, z1), glm::vec3(x1, 0, z1), glm::vec3(x1, 0, z0)}) {
      mesh.positions.push_back(p);
      mesh.normals.push_back(glm::vec3(0, 1, 0));
    }
    for (std::uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) mesh.indices.push_back(first + k);
  };
  rect(0, 0, 40, 8);  // the first comb's back, then its teeth
  for (float x : {0.0f, 12.0f, 24.0f, 36.0f}) rect(x, 8, x + 4, 28);
  rect(100, 20, 140, 28);  // the second comb, far from it in the scene
  for (float x : {6.0f, 18.0f, 30.0f}) rect(100 + x, 0, 104 + x, 20);
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({mesh})}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.triangles.size(), 18u);
  Charts charts;
  charts.mode = UnwrapMode::Charts;
  charts.texelsPerUnit = 1.0f;
  charts.chartOfTriangle.assign(18, 0);
  charts.charts.resize(2);
  for (std::uint32_t t = 0; t < 18; ++t) {
    const int c = t < 10 ? 0 : 1;
    charts.chartOfTriangle[t] = c;
    charts.charts[c].triangles.push_back(t);
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = scene.positions[scene.triangles[t][k]];
      charts.charts[c].uvs.push_back(glm::vec2(c == 0 ? p.x : p.x - 100.0f, p.z));
    }
  }
  PackOptions po;
  po.pow2 = false;
  // Turned, the teeth would run along the rows, which solid rows handle as well.
  po.rotate = false;
  const Atlas atlas = pack(scene, charts, po);
  expectCleanAtlas(scene, atlas, po);
  ASSERT_EQ(atlas.pages.size(), 1u);
  EXPECT_LE(static_cast<long long>(atlas.pages[0].width) * atlas.pages[0].height, 40 * 38)
      << atlas.pages[0].width << " x " << atlas.pages[0].height;
  const AtlasStats stats = measureAtlas(scene, atlas, po.padding);
  EXPECT_EQ(stats.overlappingTexels, 0);
  EXPECT_EQ(stats.paddingViolations, 0);
}

// Many charts (2400 random quads at 4 texels per metre, some 120,000 texels with their padding)
// without power-of-two pages: they go straight to one page of about their size, not a strip of
// the full width, no more elongated than maxAspect, clean, and the same with one thread.
TEST(PackTest, ManyChartsGetAPageOfTheirSize) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({randomQuads(2400, 20261222u)}, "quads")}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.pow2 = false;
  const Atlas atlas = unwrapAndPack(scene, UnwrapMode::Charts, 4.0f, po);
  ASSERT_GT(atlas.charts.charts.size(), 2000u);
  expectCleanAtlas(scene, atlas, po);
  ASSERT_EQ(atlas.pages.size(), 1u);
  const PageSize page = atlas.pages[0];
  EXPECT_LE(std::max(page.width, page.height), 2 * std::min(page.width, page.height) + 1);
  EXPECT_LE(std::max(page.width, page.height), 512) << page.width << " x " << page.height;
  const AtlasStats stats = measureAtlas(scene, atlas, po.padding);
  EXPECT_EQ(stats.overlappingTexels, 0);
  EXPECT_EQ(stats.paddingViolations, 0);
  Atlas one;
  tbb::task_arena oneThread(1);
  oneThread.execute([&] { one = unwrapAndPack(scene, UnwrapMode::Charts, 4.0f, po); });
  ASSERT_EQ(one.pages.size(), 1u);
  EXPECT_EQ(one.pages[0].width, page.width);
  EXPECT_EQ(one.pages[0].height, page.height);
  EXPECT_EQ(one.uvs.cornerUVs, atlas.uvs.cornerUVs);
}

// ---------------------------------------------------------------------------------------------
// Determinism: the same input gives the same atlas, bit for bit, whatever the thread count (the
// packer searches for several charts at once when it has more than one thread).

TEST_P(PackModes, Deterministic) {
  const Scene scene = manyChartsScene();
  PackOptions po;
  po.maxSize = 256;
  const Atlas a = unwrapAndPack(scene, GetParam(), 24.0f, po);
  Atlas c;
  tbb::task_arena oneThread(1);
  oneThread.execute([&] { c = unwrapAndPack(scene, GetParam(), 24.0f, po); });
  ASSERT_EQ(a.pages.size(), c.pages.size());
  for (std::size_t p = 0; p < a.pages.size(); ++p) {
    EXPECT_EQ(a.pages[p].width, c.pages[p].width);
    EXPECT_EQ(a.pages[p].height, c.pages[p].height);
  }
  EXPECT_EQ(a.uvs.cornerUVs, c.uvs.cornerUVs);
  EXPECT_EQ(a.uvs.trianglePage, c.uvs.trianglePage);
  EXPECT_EQ(a.charts.chartOfTriangle, c.charts.chartOfTriangle);
  ASSERT_EQ(a.placements.size(), c.placements.size());
  for (std::size_t i = 0; i < a.placements.size(); ++i) {
    EXPECT_EQ(a.placements[i].page, c.placements[i].page);
    EXPECT_EQ(a.placements[i].offset, c.placements[i].offset);
    EXPECT_EQ(a.placements[i].rotated, c.placements[i].rotated);
  }
}

// ---------------------------------------------------------------------------------------------
// The bundled Cornell box, as the demo unwraps it (128 texels per metre).

TEST_P(PackModes, CornellBox) {
  const fs::path path = sourceDir() / "examples" / "cornell_box.gltf";
  ASSERT_TRUE(fs::exists(path)) << path;
  const Scene scene = loadScene(path);
  for (float T : {128.0f, 512.0f}) {
    SCOPED_TRACE("T = " + std::to_string(T));
    PackOptions po;
    const Atlas atlas = unwrapAndPack(scene, GetParam(), T, po);
    expectCleanAtlas(scene, atlas, po);
    const Figures f = measure(scene, atlas);
    if (GetParam() == UnwrapMode::Charts) {
      EXPECT_LE(f.densityCV, 0.005);
      EXPECT_NEAR(f.densityMean, T, 0.005 * T);
      EXPECT_LE(f.stretchMean, 1.0 + 1e-3);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// --keep-uv: an atlas from the scene's own TEXCOORD_1.

// UV area of the non-degenerate triangles of each page.
std::vector<double> uvAreaPerPage(const Scene& scene, const Atlas& atlas) {
  std::vector<double> area(atlas.pages.size(), 0.0);
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const glm::vec2* c = &atlas.uvs.cornerUVs[3 * t];
    const glm::vec2 e1 = c[1] - c[0], e2 = c[2] - c[0];
    area[static_cast<std::size_t>(pageOf(atlas, t))] += 0.5 * std::abs(e1.x * e2.y - e1.y * e2.x);
  }
  return area;
}

// lightbake's own output baked again: the same pages, sizes, charts and UVs come back.
TEST(KeepUV, OwnExportComesBackAsPacked) {
  const auto dir = tempDir("KeepUVOwn");
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f), gridPlane(6, 4, 0.5f)})}});
  const Scene scene = loadBuilt(b);
  PackOptions po;
  po.maxSize = 64;  // two pages at this density
  const Atlas atlas = pack(scene, unwrap(scene, {UnwrapMode::Charts, 40.0f}), po);
  ASSERT_GE(atlas.pages.size(), 2u);
  ExportOptions eo;
  eo.uvs = &atlas.uvs;
  for (const PageSize& page : atlas.pages) eo.pageSizes.emplace_back(page.width, page.height);
  writeGltf(scene, dir / "unwrapped.glb", eo);
  const Scene again = loadScene(dir / "unwrapped.glb");
  ASSERT_FALSE(again.texcoords1.empty());
  const Atlas kept = atlasFromLightmapUVs(again, 40.0f, po);
  ASSERT_EQ(kept.pages.size(), atlas.pages.size());
  for (std::size_t p = 0; p < atlas.pages.size(); ++p) {
    EXPECT_EQ(kept.pages[p].width, atlas.pages[p].width);
    EXPECT_EQ(kept.pages[p].height, atlas.pages[p].height);
  }
  EXPECT_EQ(kept.charts.charts.size(), atlas.charts.charts.size());
  const std::vector<double> a = uvAreaPerPage(scene, atlas), k = uvAreaPerPage(again, kept);
  for (std::size_t p = 0; p < a.size(); ++p) EXPECT_NEAR(k[p], a[p], 1e-6);
  const AtlasStats stats = measureAtlas(again, kept, po.padding);
  EXPECT_EQ(stats.overlappingTexels, 0);
  EXPECT_EQ(stats.paddingViolations, 0);
  EXPECT_NEAR(stats.densityMean, 40.0, 0.01 * 40.0);
  // Every chart's texel coordinates map back to its UVs through its placement.
  for (std::size_t c = 0; c < kept.charts.charts.size(); ++c) {
    const Chart& chart = kept.charts.charts[c];
    const PageSize& page = kept.pages[static_cast<std::size_t>(kept.placements[c].page)];
    for (std::size_t i = 0; i < chart.triangles.size(); ++i)
      for (int j = 0; j < 3; ++j) {
        const glm::vec2 texel = chart.uvs[3 * i + j] + glm::vec2(kept.placements[c].offset);
        const glm::vec2 uv = kept.uvs.cornerUVs[3 * chart.triangles[i] + j];
        EXPECT_NEAR(texel.x, uv.x * page.width, 1e-3);
        EXPECT_NEAR(texel.y, uv.y * page.height, 1e-3);
      }
  }
  fs::remove_all(dir);
}

// Someone else's UVs with no recorded page: one square page with the asked density.
TEST(KeepUV, ForeignUVsGetAPageOfTheAskedDensity) {
  const auto dir = tempDir("KeepUVForeign");
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(2.0f)})}});  // 4 square metres
  const Scene scene = loadBuilt(b);
  LightmapUVs uvs;
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = scene.positions[scene.triangles[t][k]];
      uvs.cornerUVs.push_back(glm::vec2(p.x + 1.0f, p.z + 1.0f) * 0.25f);  // a quarter of the page
    }
  ExportOptions eo;
  eo.uvs = &uvs;
  writeGltf(scene, dir / "foreign.glb", eo);
  const Scene again = loadScene(dir / "foreign.glb");
  PackOptions po;
  // 2 m at 40 texels per metre on half the page's side: 160 texels a side, 256 in powers of two.
  Atlas kept = atlasFromLightmapUVs(again, 40.0f, po);
  ASSERT_EQ(kept.pages.size(), 1u);
  EXPECT_EQ(kept.pages[0].width, 256);
  EXPECT_EQ(kept.pages[0].height, 256);
  EXPECT_EQ(kept.charts.charts.size(), 1u);
  po.pow2 = false;
  kept = atlasFromLightmapUVs(again, 40.0f, po);
  EXPECT_EQ(kept.pages[0].width, 160);
  po.maxSize = 128;
  kept = atlasFromLightmapUVs(again, 40.0f, po);
  EXPECT_EQ(kept.pages[0].width, 128);
  EXPECT_FALSE(kept.warnings.empty());

  // UVs outside the page, and no UVs at all, are errors that name the file.
  for (glm::vec2& uv : uvs.cornerUVs) uv = uv * 8.0f - 1.0f;
  writeGltf(scene, dir / "outside.glb", eo);
  try {
    atlasFromLightmapUVs(loadScene(dir / "outside.glb"), 40.0f, po);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside [0,1]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside.glb"), std::string::npos) << e.what();
  }
  try {
    atlasFromLightmapUVs(scene, 40.0f, po);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("TEXCOORD_1"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Pack, PackModes, ::testing::Values(UnwrapMode::Axis, UnwrapMode::Charts),
                         ModeParamName());

}  // namespace
}  // namespace lightbake::test

namespace lightbake::test {
namespace {

// --texels-per-unit auto: a 1 m^2 quad gets sqrt(131072) = 362 texels a metre (its 128K
// texels), a 100 m floor the plain 16, and pages too small for 128K texels a quarter of theirs.
TEST(PackTest, AutoDensityGivesSmallScenesTheirTexels) {
  auto density = [](float size, const PackOptions& pack) {
    GltfBuilder b;
    b.addNode({{"mesh", b.addMesh({makeQuad(size)})}});
    return defaultTexelsPerUnit(loadBuilt(b, "auto_density"), pack);
  };
  EXPECT_NEAR(density(1.0f, PackOptions{}), std::sqrt(kDefaultLeastTexels), 0.01);
  EXPECT_EQ(density(100.0f, PackOptions{}), kDefaultTexelsPerUnit);
  PackOptions small;
  small.maxSize = 64;
  small.maxPages = 4;
  EXPECT_NEAR(density(1.0f, small), std::sqrt(0.25 * 4 * 64 * 64), 0.01);
}
// ---------------------------------------------------------------------------------------------
// The last page of few charts is searched in more orders and with charts never turned, as
// xatlas's bruteForce does: rectangles cut from a 64 x 64 square by guillotine cuts 2 texels
// (the padding) wide, charts made by hand at 1 texel per metre, tile that square exactly, so
// 64 x 64 is the smallest page that holds them. In the packing order alone (longest side first,
// lowest then leftmost) they need a larger page; the search finds the square.

// Rectangles (x0, y0, x1, y1) tiling `r` with gaps of 2: cut across its longer side at a random
// place, `depth` times deep, leaving no side under 6.
void guillotine(glm::ivec4 r, int depth, std::mt19937& rng, std::vector<glm::ivec4>& out) {
  const int w = r.z - r.x, h = r.w - r.y;
  const bool acrossX = w >= h;
  const int side = acrossX ? w : h;
  if (depth == 0 || side < 2 * 6 + 2) {
    out.push_back(r);
    return;
  }
  const int cut = 6 + static_cast<int>(rng() % static_cast<unsigned>(side - 2 * 6 - 2 + 1));
  glm::ivec4 a = r, b = r;
  if (acrossX) {
    a.z = r.x + cut;
    b.x = a.z + 2;
  } else {
    a.w = r.y + cut;
    b.y = a.w + 2;
  }
  guillotine(a, depth - 1, rng, out);
  guillotine(b, depth - 1, rng, out);
}

// Charts each the union of some rectangles (two triangles each), far apart in the scene.
std::pair<Scene, Charts> rectangleUnionCharts(const std::vector<std::vector<glm::ivec4>>& unions) {
  MeshData mesh;
  std::vector<int> chartOf;
  for (std::size_t k = 0; k < unions.size(); ++k)
    for (const glm::ivec4& ri : unions[k]) {
      const float dx = 1000.0f * static_cast<float>(k);
      const glm::vec4 r(ri);
      const auto first = static_cast<std::uint32_t>(mesh.positions.size());
      for (const glm::vec3& p : {glm::vec3(dx + r.x, 0, r.y), glm::vec3(dx + r.x, 0, r.w),
                                 glm::vec3(dx + r.z, 0, r.w), glm::vec3(dx + r.z, 0, r.y)}) {
        mesh.positions.push_back(p);
        mesh.normals.push_back(glm::vec3(0, 1, 0));
      }
      for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) mesh.indices.push_back(first + i);
      chartOf.insert(chartOf.end(), 2, static_cast<int>(k));
    }
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({mesh})}});
  Scene scene = loadBuilt(b);
  Charts charts;
  charts.mode = UnwrapMode::Charts;
  charts.texelsPerUnit = 1.0f;
  charts.chartOfTriangle.assign(scene.triangles.size(), 0);
  charts.charts.resize(unions.size());
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    const int c = chartOf[t];
    charts.chartOfTriangle[t] = c;
    charts.charts[c].triangles.push_back(t);
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = scene.positions[scene.triangles[t][k]];
      charts.charts[c].uvs.push_back(glm::vec2(p.x - 1000.0f * static_cast<float>(c), p.z));
    }
  }
  return {std::move(scene), std::move(charts)};
}

// The rectangles as a scene and hand-made charts, one per rectangle (two triangles), far apart.
std::pair<Scene, Charts> rectangleCharts(const std::vector<glm::ivec4>& rects) {
  std::vector<std::vector<glm::ivec4>> unions;
  for (const glm::ivec4& r : rects) unions.push_back({r});
  return rectangleUnionCharts(unions);
}

// measureAtlas finds no overlap and no padding violation, and one thread packs the same UVs.
void expectMeasuredCleanOnOneThreadToo(const Scene& scene, const Charts& charts,
                                       const PackOptions& po, const Atlas& atlas) {
  const AtlasStats stats = measureAtlas(scene, atlas, po.padding);
  EXPECT_EQ(stats.overlappingTexels, 0);
  EXPECT_EQ(stats.paddingViolations, 0);
  Atlas one;
  tbb::task_arena oneThread(1);
  oneThread.execute([&] { one = pack(scene, charts, po); });
  EXPECT_EQ(one.uvs.cornerUVs, atlas.uvs.cornerUVs);
}

TEST(PackTest, FewChartsSearchFindsTheTightPage) {
  // Eight rectangles each. The charts grown by half the padding (1 texel) take 66 x 66 cells, so
  // no page within 2:1 smaller than 64 x 64 can hold them. The packing order, and largest
  // rectangle first, alone gave 62 x 70, 88 x 50 and 75 x 60 (the search before this one).
  for (std::uint32_t seed : {4u, 26u, 16u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::vector<glm::ivec4> rects;
    guillotine(glm::ivec4(0, 0, 64, 64), 3, rng, rects);
    ASSERT_EQ(rects.size(), 8u);
    long long cells = 0;
    for (const glm::ivec4& r : rects)
      cells += static_cast<long long>(r.z - r.x + 2) * (r.w - r.y + 2);
    ASSERT_EQ(cells, 66 * 66);
    auto [scene, charts] = rectangleCharts(rects);
    PackOptions po;
    po.pow2 = false;
    const Atlas atlas = pack(scene, charts, po);
    expectCleanAtlas(scene, atlas, po);
    ASSERT_EQ(atlas.pages.size(), 1u);
    EXPECT_EQ(atlas.pages[0].width, 64);
    EXPECT_EQ(atlas.pages[0].height, 64);
    expectMeasuredCleanOnOneThreadToo(scene, charts, po, atlas);
  }
}

// Last pages of every chart count around the bounds of the few-chart searches (48: more
// orders and strips; 64: two orders bisected) pack cleanly onto one page at any thread count.
// 49 to 64 charts once read a second trial order that only 48 or fewer got.
TEST(PackTest, LastPagesAroundTheSearchBoundsPackCleanly) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> side(2, 9);
  for (int count : {47, 48, 49, 56, 64, 65}) {
    SCOPED_TRACE(std::to_string(count) + " charts");
    std::vector<glm::ivec4> rects;
    for (int k = 0; k < count; ++k) rects.emplace_back(0, 0, side(rng), side(rng));
    auto [scene, charts] = rectangleCharts(rects);
    PackOptions po;
    po.pow2 = false;
    const Atlas atlas = pack(scene, charts, po);
    expectCleanAtlas(scene, atlas, po);
    ASSERT_EQ(atlas.pages.size(), 1u);
    expectMeasuredCleanOnOneThreadToo(scene, charts, po, atlas);
  }
}

TEST(PackTest, TwoLShapesTileWithAHalfTurn) {
  // Two equal L shapes, 42 x 40: a 42 x 20 bar and a 20 x 20 arm on its left half. One turned
  // half a turn fills the other's notch, 2 texels apart everywhere: 42 x 62 (2604 texels), the
  // least page that holds them (side by side they take 42 x 82 or 86 x 40; turned a quarter
  // against each other, at least 64 x 42). Only the extent packing, with its half turns, finds
  // it; the search before it gave 42 x 82.
  const std::vector<glm::ivec4> l{glm::ivec4(0, 0, 42, 20), glm::ivec4(0, 20, 20, 40)};
  auto [scene, charts] = rectangleUnionCharts({l, l});
  PackOptions po;
  po.pow2 = false;
  const Atlas atlas = pack(scene, charts, po);
  expectCleanAtlas(scene, atlas, po);
  ASSERT_EQ(atlas.pages.size(), 1u);
  EXPECT_EQ(std::min(atlas.pages[0].width, atlas.pages[0].height), 42);
  EXPECT_EQ(std::max(atlas.pages[0].width, atlas.pages[0].height), 62);
  const AtlasStats stats = measureAtlas(scene, atlas, po.padding);
  EXPECT_EQ(stats.overlappingTexels, 0);
  EXPECT_EQ(stats.paddingViolations, 0);
  EXPECT_NEAR(stats.utilization, 2.0 * (42 * 20 + 20 * 20) / (42 * 62), 1e-6);
}

}  // namespace
}  // namespace lightbake::test

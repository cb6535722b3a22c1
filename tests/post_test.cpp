// Light-map clean-up against known answers: no light through a closed wall at any texel density
// (texel validity, unocclude, refill), bilinear lookups that never read black or another chart
// (dilation), and continuous light across chart seams (stitching).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <string>

#include <tbb/global_control.h>

#include <lightbake/bake.h>
#include <lightbake/error.h>
#include <lightbake/post.h>

#include "core/math.h"
#include "post/post_internal.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

void addPointLight(GltfBuilder& b, double intensity, const glm::vec3& position) {
  nlohmann::json& lights = b.json()["extensions"]["KHR_lights_punctual"]["lights"];
  lights.push_back({{"type", "point"}, {"intensity", intensity}});
  b.addNode({{"translation", {position.x, position.y, position.z}},
             {"extensions", {{"KHR_lights_punctual", {{"light", lights.size() - 1}}}}}});
  b.json()["extensionsUsed"] = {"KHR_lights_punctual"};
}

// A rectangle c +- u +- v facing u x v (two triangles).
MeshData rectangle(const glm::vec3& c, const glm::vec3& u, const glm::vec3& v) {
  MeshData m;
  const glm::vec3 n = glm::normalize(glm::cross(u, v));
  for (const glm::vec2& k :
       {glm::vec2(-1, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(-1, 1)}) {
    m.positions.push_back(c + k.x * u + k.y * v);
    m.normals.push_back(n);
  }
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

// An axis-aligned box from lo to hi with outward faces.
MeshData box(const glm::vec3& lo, const glm::vec3& hi) {
  MeshData m = makeCube(0.5f);
  for (glm::vec3& p : m.positions) p = lo + (p + glm::vec3(0.5f)) * (hi - lo);
  return m;
}

// Two rooms 1.5 m x 2 m x 2 m side by side, x < 0 lit by a point light, x > 0 dark, separated by
// a closed single-sided wall 5 cm thick (|x - wallCentre| < 0.025) that reaches below the floor
// and above the ceiling. ONE floor quad (node "floor") runs under the wall through both rooms,
// so some of its texels lie inside the wall. The outer walls overlap at the corners, so no
// crack lets light out.
constexpr float kWallHalf = 0.025f;
GltfBuilder twoRooms(float wallCentre = 0.0f) {
  GltfBuilder b;
  auto place = [&](const MeshData& m, const char* name) {
    b.addNode({{"mesh", b.addMesh({m})}, {"name", name}});
  };
  place(rectangle({0, 0, 0}, {1.5f, 0, 0}, {0, 0, -1.0f}), "floor");
  place(rectangle({0, 2, 0}, {1.5f, 0, 0}, {0, 0, 1.0f}), "ceiling");
  place(rectangle({-1.5f, 1, 0}, {0, 1.1f, 0}, {0, 0, 1.1f}), "west");
  place(rectangle({1.5f, 1, 0}, {0, 0, 1.1f}, {0, 1.1f, 0}), "east");
  place(rectangle({0, 1, -1.0f}, {1.6f, 0, 0}, {0, 1.1f, 0}), "north");
  place(rectangle({0, 1, 1.0f}, {0, 1.1f, 0}, {1.6f, 0, 0}), "south");
  place(box({wallCentre - kWallHalf, -0.1f, -1.1f}, {wallCentre + kWallHalf, 2.1f, 1.1f}),
        "divider");
  addPointLight(b, 20.0, {-0.75f, 1.5f, 0.0f});
  return b;
}

struct Baked {
  Atlas atlas;
  BakeResult result;
  PostStats post;
};

Baked bakeAndClean(const Scene& scene, float texelsPerUnit, BakeOptions bakeOptions,
                   const PostOptions& postOptions = {}, PackOptions packOptions = {}) {
  UnwrapOptions uo;
  uo.texelsPerUnit = texelsPerUnit;
  Baked b;
  b.atlas = pack(scene, unwrap(scene, uo), packOptions);
  b.result = bake(scene, b.atlas, bakeOptions);
  b.post = cleanLightmaps(scene, b.atlas, b.result, postOptions);
  return b;
}

BakeOptions quickBake(int samples = 4, int bounces = 1) {
  BakeOptions o;
  o.samples = samples;
  o.bounces = bounces;
  return o;
}

// Luminance of a float colour, in double.
double luminance(const glm::vec3& c) {
  return lightbake::luminance(glm::dvec3(c));
}

// Bilinear lookup of `page` at `uv` in texels (texel centres at half-integers), clamped to the
// page like a CLAMP_TO_EDGE sampler.
glm::dvec3 bilinear(const LightmapPage& page, const glm::dvec2& uv) {
  const glm::dvec2 q = uv - 0.5;
  const int x0 = static_cast<int>(std::floor(q.x)), y0 = static_cast<int>(std::floor(q.y));
  const double fx = q.x - x0, fy = q.y - y0;
  glm::dvec3 sum(0.0);
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int x = std::clamp(x0 + dx, 0, page.width - 1);
      const int y = std::clamp(y0 + dy, 0, page.height - 1);
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      sum += w * glm::dvec3(page.irradianceOverPi[static_cast<std::size_t>(y) * page.width + x]);
    }
  return sum;
}

std::uint32_t instanceNamed(const Scene& scene, const std::string& name) {
  for (std::uint32_t i = 0; i < scene.instances.size(); ++i)
    if (scene.instances[i].name == name) return i;
  ADD_FAILURE() << "no instance " << name;
  return 0;
}

// Light-map position (page, texels) of the point (x, 0, z) of the floor.
bool floorUv(const Scene& scene, const Atlas& atlas, std::uint32_t floor, double x, double z,
             int& page, glm::dvec2& uv) {
  const PrimitiveInstance& inst = scene.instances[floor];
  for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
    glm::dvec2 p[3];
    for (int k = 0; k < 3; ++k) p[k] = glm::dvec2(corner(scene, t, k).x, corner(scene, t, k).z);
    const double d = (p[1].y - p[2].y) * (p[0].x - p[2].x) + (p[2].x - p[1].x) * (p[0].y - p[2].y);
    const double b0 = ((p[1].y - p[2].y) * (x - p[2].x) + (p[2].x - p[1].x) * (z - p[2].y)) / d;
    const double b1 = ((p[2].y - p[0].y) * (x - p[2].x) + (p[0].x - p[2].x) * (z - p[2].y)) / d;
    const double b2 = 1 - b0 - b1;
    if (b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9) continue;
    page = atlas.uvs.trianglePage.empty() ? 0 : atlas.uvs.trianglePage[t];
    const glm::dvec2 size(atlas.pages[page].width, atlas.pages[page].height);
    uv = (b0 * glm::dvec2(atlas.uvs.cornerUVs[3 * t]) +
          b1 * glm::dvec2(atlas.uvs.cornerUVs[3 * t + 1]) +
          b2 * glm::dvec2(atlas.uvs.cornerUVs[3 * t + 2])) *
         size;
    return true;
  }
  return false;
}

// Calls visit(page, texel, sample position) for every covered texel of the floor.
template <typename Visit>
void forFloorTexels(const Scene& scene, const Baked& b, std::uint32_t floor, Visit visit) {
  for (std::size_t p = 0; p < b.result.samples.size(); ++p) {
    const TexelSamples& s = b.result.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0 &&
          scene.triangleInstance[static_cast<std::size_t>(s.triangle[i])] == floor)
        visit(p, i, s.position[i]);
  }
}

// Where the floor's texel centres fall along x (the floor's own chart fixes its texel grid).
std::vector<float> floorTexelCentres(const Scene& scene, const Atlas& atlas) {
  const std::uint32_t floor = instanceNamed(scene, "floor");
  std::vector<float> xs;
  for (const TexelSamples& s : rasterizeTexels(scene, atlas))
    for (std::size_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0 &&
          scene.triangleInstance[static_cast<std::size_t>(s.triangle[i])] == floor &&
          std::abs(s.position[i].z) < 0.5f)
        xs.push_back(s.position[i].x);
  return xs;
}

Atlas packAt(const Scene& scene, float texelsPerUnit) {
  UnwrapOptions uo;
  uo.texelsPerUnit = texelsPerUnit;
  return pack(scene, unwrap(scene, uo), PackOptions{});
}

// The wall placed so that a column of floor texel centres lies 1 cm from its middle, on the
// dark side: the texels that would mix both rooms' light if refilled from both sides.
float wallCentreForDensity(float density) {
  const Scene probe = loadBuilt(twoRooms(), "post_leak_probe");
  const std::vector<float> xs = floorTexelCentres(probe, packAt(probe, density));
  float nearest = xs.at(0);
  for (float x : xs)
    if (std::abs(x) < std::abs(nearest)) nearest = x;
  return nearest - 0.4f * kWallHalf;
}

struct LeakFigures {
  double litMean = 0.0;
  double darkTexelMax = 0.0;  // over floor texels whose sample is in the dark room
  double lookupMax = 0.0;     // over bilinear lookups on the dark floor
  double worstX = 0.0;
  int darkTexels = 0, lookups = 0;
};

LeakFigures measureLeak(const Scene& scene, const Baked& b, float wallCentre, float density) {
  const std::uint32_t floor = instanceNamed(scene, "floor");
  LeakFigures f;
  int litCount = 0;
  forFloorTexels(scene, b, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
    const double value = luminance(b.result.pages[p].irradianceOverPi[i]);
    EXPECT_TRUE(std::isfinite(value));
    if (at.x < wallCentre - 0.1f) {
      f.litMean += value;
      ++litCount;
    } else if (at.x > wallCentre + kWallHalf) {
      f.darkTexelMax = std::max(f.darkTexelMax, value);
      ++f.darkTexels;
    }
  });
  if (litCount > 0) f.litMean /= litCount;
  // What a renderer reads on the dark floor. A texel's value reaches one texel from its centre,
  // so a texel straddling the wall, or sitting in it nearer the lit face, rightly lights the dark
  // floor up to one texel from the wall's middle: lookups start there (or at the wall's face).
  const double texel = 1.0 / density;
  const double start = wallCentre + std::max<double>(kWallHalf, texel) + 1e-3;
  for (double x = start; x < 1.5; x += 0.25 * texel)
    for (double z = -0.95; z <= 0.95; z += 0.1) {
      int page;
      glm::dvec2 uv;
      if (!floorUv(scene, b.atlas, floor, x, z, page, uv)) continue;
      const double value = luminance(glm::vec3(bilinear(b.result.pages[page], uv)));
      if (value > f.lookupMax) f.lookupMax = value, f.worstX = x;
      ++f.lookups;
    }
  return f;
}

// The links between texels that see each other split the floor's chart where the wall stands on
// it, and nowhere else; a curved chart (a smooth cylinder) stays in one piece.
TEST(PostRegions, AWallSplitsTheFloorAndACurveDoesNot) {
  const Scene scene = loadBuilt(twoRooms(0.0f), "post_regions");
  const std::uint32_t floor = instanceNamed(scene, "floor");
  const Baked b = bakeAndClean(scene, 20.0f, quickBake(1, 0));
  std::vector<std::vector<std::int32_t>> regions;
  for (const LightmapPage& page : b.result.pages) {
    std::vector<std::int32_t> chart(page.covered.size(), -1);
    const TexelSamples& s = b.result.samples[regions.size()];
    for (std::size_t i = 0; i < chart.size(); ++i)
      if (s.triangle[i] >= 0)
        chart[i] = b.atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
    regions.push_back(post::linkedRegions(page, chart));
  }
  std::set<std::pair<std::size_t, std::int32_t>> west, east;
  forFloorTexels(scene, b, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
    if (at.x < -0.1f) west.insert({p, regions[p][i]});
    if (at.x > 0.1f) east.insert({p, regions[p][i]});
  });
  EXPECT_EQ(west.size(), 1u);
  EXPECT_EQ(east.size(), 1u);
  EXPECT_NE(*west.begin(), *east.begin());

  GltfBuilder round;
  round.addNode({{"mesh", round.addMesh({cylinder(0.5, 1.0, 48)})}});
  const Scene curved = loadBuilt(round, "post_regions_cylinder");
  const Baked c = bakeAndClean(curved, 40.0f, quickBake(1, 0));
  std::size_t covered = 0;
  std::set<std::pair<std::size_t, std::int32_t>> pieces;
  for (std::size_t p = 0; p < c.result.pages.size(); ++p) {
    const LightmapPage& page = c.result.pages[p];
    const TexelSamples& s = c.result.samples[p];
    std::vector<std::int32_t> chart(page.covered.size(), -1);
    for (std::size_t i = 0; i < chart.size(); ++i)
      if (s.triangle[i] >= 0)
        chart[i] = c.atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
    for (std::int32_t r : post::linkedRegions(page, chart))
      if (r >= 0) pieces.insert({p, r}), ++covered;
  }
  ASSERT_GT(covered, 1000u);
  ASSERT_LT(c.atlas.charts.charts.size(), 10u) << "a smooth cylinder should unwrap to few charts";
  EXPECT_EQ(pieces.size(), c.atlas.charts.charts.size()) << "each curved chart one region";
}

class PostLeak : public ::testing::TestWithParam<float> {};

TEST_P(PostLeak, NoLightReachesTheDarkRoomFloor) {
  const float density = GetParam();
  const float wallCentre = wallCentreForDensity(density);
  const Scene scene = loadBuilt(twoRooms(wallCentre), "post_leak");
  {
    // The premise: some floor texel centres lie in the dark half of the wall.
    const std::vector<float> xs = floorTexelCentres(scene, packAt(scene, density));
    ASSERT_TRUE(std::any_of(xs.begin(), xs.end(), [&](float x) {
      return x > wallCentre + 0.1f * kWallHalf && x < wallCentre + 0.7f * kWallHalf;
    }));
  }
  const Baked b = bakeAndClean(scene, density, quickBake());
  const LeakFigures f = measureLeak(scene, b, wallCentre, density);
  std::printf(
      "leak at %g texels/m: lit floor mean %.4f; dark floor: texel max %.3g (%.2g of lit), "
      "bilinear lookup max %.3g (%.2g of lit) over %d lookups\n",
      density, f.litMean, f.darkTexelMax, f.darkTexelMax / f.litMean, f.lookupMax,
      f.lookupMax / f.litMean, f.lookups);
  ASSERT_GT(f.litMean, 0.1);
  ASSERT_GT(f.darkTexels, 0);
  EXPECT_GT(f.lookups, 100);
  EXPECT_LE(f.darkTexelMax, 1e-3 * f.litMean) << "a dark-room texel";
  EXPECT_LE(f.lookupMax, 1e-3 * f.litMean) << "bilinear lookup at x = " << f.worstX;

  // Without unocclude, those texels stay in the wall, are invalid and are refilled from valid
  // texels around them, which at densities under 40 texels/m include the lit room's.
  if (density < 40.0f) {
    BakeOptions kept = quickBake();
    kept.unocclude = false;
    const Baked leaky = bakeAndClean(scene, density, kept);
    const double leak = measureLeak(scene, leaky, wallCentre, density).lookupMax;
    std::printf("  without unocclude: dark floor lookup max %.3g (%.2g of lit)\n", leak,
                leak / f.litMean);
    EXPECT_GT(leak, 1e-3 * f.litMean);
  }
}

INSTANTIATE_TEST_SUITE_P(Densities, PostLeak, ::testing::Values(4.0f, 10.0f, 25.0f, 60.0f),
                         [](const auto& info) {
                           return std::to_string(static_cast<int>(info.param)) + "PerMetre";
                         });

// Issue 14's leak figure: the wall placed at sub-texel offsets, charts cut at the contacts
// (cutAtContacts), both unwrap modes. The dark room's floor must read no light: its texels' mean
// within 0.1% of the lit floor's, and every bilinear lookup 2 cm or more from the wall within 1%.
struct ContactLeakCase {
  float density;
  UnwrapMode mode;
  float offset;  // of the wall's centre, in texels
};

class ContactLeak : public ::testing::TestWithParam<ContactLeakCase> {};

struct DarkFloor {
  double litMean = 0.0, darkMean = 0.0, lookupMax = 0.0, worstX = 0.0;
  int darkTexels = 0, lookups = 0;
};

DarkFloor measureDarkFloor(bool cut, const ContactLeakCase& c) {
  const float wallCentre = c.offset / c.density;
  Scene scene = loadBuilt(twoRooms(wallCentre), "contact_leak");
  UnwrapOptions uo;
  uo.texelsPerUnit = c.density;
  uo.mode = c.mode;
  if (cut) cutAtContacts(scene, uo);
  Baked b;
  b.atlas = pack(scene, unwrap(scene, uo), PackOptions{});
  b.result = bake(scene, b.atlas, quickBake());
  b.post = cleanLightmaps(scene, b.atlas, b.result, PostOptions{});
  const std::uint32_t floor = instanceNamed(scene, "floor");
  DarkFloor f;
  int lit = 0;
  forFloorTexels(scene, b, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
    const double value = luminance(b.result.pages[p].irradianceOverPi[i]);
    if (at.x < wallCentre - kWallHalf) {
      f.litMean += value;
      ++lit;
    } else if (at.x > wallCentre + kWallHalf) {
      f.darkMean += value;
      ++f.darkTexels;
    }
  });
  if (lit > 0) f.litMean /= lit;
  if (f.darkTexels > 0) f.darkMean /= f.darkTexels;
  for (double x = wallCentre + kWallHalf + 0.02; x < 1.5; x += 0.01)
    for (double z = -0.95; z <= 0.95; z += 0.05) {
      int page;
      glm::dvec2 uv;
      if (!floorUv(scene, b.atlas, floor, x, z, page, uv)) continue;
      const double value = luminance(glm::vec3(bilinear(b.result.pages[page], uv)));
      if (value > f.lookupMax) f.lookupMax = value, f.worstX = x;
      ++f.lookups;
    }
  return f;
}

TEST_P(ContactLeak, NoLightCrossesTheWall) {
  const ContactLeakCase c = GetParam();
  const DarkFloor f = measureDarkFloor(true, c);
  std::printf(
      "%s %g texels/m, wall at +%.2f texel: lit mean %.4f; dark mean %.3g (%.2g of lit), "
      "lookup max %.3g (%.2g of lit) at x = %.3f over %d lookups\n",
      c.mode == UnwrapMode::Axis ? "axis" : "charts", c.density, c.offset, f.litMean, f.darkMean,
      f.darkMean / f.litMean, f.lookupMax, f.lookupMax / f.litMean, f.worstX, f.lookups);
  ASSERT_GT(f.litMean, 0.1);
  ASSERT_GT(f.darkTexels, 0);
  ASSERT_GT(f.lookups, 1000);
  EXPECT_LE(f.darkMean, 1e-3 * f.litMean);
  EXPECT_LE(f.lookupMax, 1e-2 * f.litMean) << "at x = " << f.worstX;
}

std::vector<ContactLeakCase> contactLeakCases() {
  std::vector<ContactLeakCase> cases;
  for (UnwrapMode mode : {UnwrapMode::Charts, UnwrapMode::Axis})
    for (float density : {4.0f, 6.0f, 10.0f, 25.0f})
      for (float offset : {0.0f, 0.3f, 0.65f}) cases.push_back({density, mode, offset});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(DensitiesModesOffsets, ContactLeak,
                         ::testing::ValuesIn(contactLeakCases()), [](const auto& info) {
                           const ContactLeakCase& c = info.param;
                           return std::string(c.mode == UnwrapMode::Axis ? "Axis" : "Charts") +
                                  std::to_string(static_cast<int>(c.density)) + "PerMetreAt" +
                                  std::to_string(static_cast<int>(100 * c.offset));
                         });

// What the cut is for: without it, at low density, lookups near the wall read the lit room
// beyond the 1% the cut test allows (at some wall offset).
TEST(ContactLeakWithoutCuts, LookupsNearTheWallReadTheLitRoom) {
  for (float density : {4.0f, 6.0f}) {
    double worst = 0.0;
    for (float offset : {0.0f, 0.3f, 0.65f}) {
      const DarkFloor f = measureDarkFloor(false, {density, UnwrapMode::Charts, offset});
      std::printf(
          "without cuts, %g texels/m, wall at +%.2f texel: lookup max %.3g of lit at "
          "x = %.3f\n",
          density, offset, f.lookupMax / f.litMean, f.worstX);
      worst = std::max(worst, f.lookupMax / f.litMean);
    }
    EXPECT_GT(worst, 1e-2) << density << " texels/m";
  }
}

// A box on a floor, its footprint hidden by the contact cuts (no chart, no texels): the bake
// gives no NaN anywhere and the same light on the floor round the box, texel for texel, as when
// the footprint keeps a chart of its own (the hidden flags cleared). Direct light from a point
// light is exact (one shadow ray per texel), and the floor's texel grid is fixed by its outline,
// so the two bakes' floor texels sit at the same places and must agree to rounding.
TEST(HiddenPieces, ABakeWithAHiddenFootprintKeepsTheLightElsewhere) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)})}, {"name", "floor"}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, {0.3f, 0.5f, -0.2f})})}, {"name", "box"}});
  addPointLight(b, 30.0, {-0.8f, 2.0f, 0.6f});
  Scene hidden = loadBuilt(b, "post_hidden");
  UnwrapOptions uo;
  uo.texelsPerUnit = 16.0f;
  const ContactCuts cuts = cutAtContacts(hidden, uo);
  ASSERT_EQ(cuts.hiddenPieces, 2u) << "the footprint, the box's bottom";
  Scene shown = hidden;
  shown.triangleHidden.clear();
  const std::uint32_t floor = instanceNamed(hidden, "floor");
  for (int bounces : {0, 1}) {
    const Baked h = bakeAndClean(hidden, uo.texelsPerUnit, quickBake(4, bounces));
    const Baked s = bakeAndClean(shown, uo.texelsPerUnit, quickBake(4, bounces));
    EXPECT_EQ(s.atlas.charts.charts.size(), h.atlas.charts.charts.size() + 2)
        << "the footprint, the box's bottom";
    for (const Baked* baked : {&h, &s})
      for (const LightmapPage& page : baked->result.pages)
        for (const glm::vec3& c : page.irradianceOverPi)
          ASSERT_TRUE(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z));
    // Floor texels of the shown bake by position (0.1 mm), outside the footprint.
    std::map<std::array<long long, 3>, double> shownAt;
    auto key = [](const glm::vec3& p) {
      return std::array<long long, 3>{std::llround(p.x * 1e4), std::llround(p.y * 1e4),
                                      std::llround(p.z * 1e4)};
    };
    forFloorTexels(shown, s, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
      const std::int32_t t = s.result.samples[p].triangle[i];
      if (hidden.triangleHidden[static_cast<std::size_t>(t)]) return;  // the footprint's own
      shownAt[key(at)] = luminance(s.result.pages[p].irradianceOverPi[i]);
    });
    int matched = 0, total = 0, inFootprint = 0;
    double worst = 0.0, sumH = 0.0, sumS = 0.0;
    forFloorTexels(hidden, h, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
      ++total;
      const std::int32_t t = h.result.samples[p].triangle[i];
      inFootprint += hidden.triangleHidden[static_cast<std::size_t>(t)];
      auto it = shownAt.find(key(at));
      if (it == shownAt.end()) return;
      const double v = luminance(h.result.pages[p].irradianceOverPi[i]);
      ++matched;
      sumH += v;
      sumS += it->second;
      worst = std::max(worst, std::abs(v - it->second) / std::max(it->second, 1e-3));
    });
    std::printf(
        "hidden footprint, %d bounces: %d of %d floor texels matched, worst difference "
        "%.3g, mean %.5f against %.5f\n",
        bounces, matched, total, worst, sumH / std::max(matched, 1), sumS / std::max(matched, 1));
    EXPECT_EQ(inFootprint, 0) << "no texel samples a hidden triangle";
    EXPECT_GE(matched, total * 95 / 100) << "the floor's texels sit where they did";
    if (bounces == 0) {
      EXPECT_LE(worst, 1e-4) << "direct light is exact";
    }
    EXPECT_NEAR(sumH / matched, sumS / matched, 0.02 * sumS / matched);
  }
}

TEST(PostValidity, FloorUnderTheWallIsInvalidAndUnoccludeMovesItOut) {
  const Scene scene = loadBuilt(twoRooms(), "post_validity");
  const std::uint32_t floor = instanceNamed(scene, "floor");
  BakeOptions kept = quickBake();
  kept.unocclude = false;
  const Baked before = bakeAndClean(scene, 25.0f, kept);
  EXPECT_EQ(before.result.stats.unoccludedTexels, 0u);
  int inside = 0;
  forFloorTexels(scene, before, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
    // Away from the outer walls, which run through the wall and show it their fronts.
    if (std::abs(at.x) >= kWallHalf - 1e-3f || std::abs(at.z) > 0.8f) return;
    ++inside;
    EXPECT_GE(before.result.pages[p].backfaceFraction[i], 0.5f)
        << "x = " << at.x << ", z = " << at.z;
    EXPECT_EQ(before.result.pages[p].valid[i], 0) << "texel at x = " << at.x;
  });
  EXPECT_GT(inside, 20);  // a column of texels under the wall
  EXPECT_GE(before.post.invalidTexels, static_cast<std::uint64_t>(inside));
  EXPECT_EQ(before.post.refilledTexels, before.post.invalidTexels);

  const Baked after = bakeAndClean(scene, 25.0f, quickBake());
  EXPECT_GT(after.result.stats.unoccludedTexels, static_cast<std::uint64_t>(inside));
  // What stays invalid lies outside both rooms (the outer walls and the wall beyond the floor
  // and the ceiling), with no face near enough to step out through.
  EXPECT_LT(after.post.invalidTexels, before.post.invalidTexels);
  // At 4 cm texels every floor sample in the 5 cm wall is within a texel of a face: all out.
  forFloorTexels(scene, after, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
    EXPECT_GE(std::abs(at.x), kWallHalf) << "a sample left in the wall";
    EXPECT_EQ(after.result.pages[p].valid[i], 1);
  });
}

// A closed 2 m room (faces in) lit by a point light, with a 1 m single-sided panel (facing down,
// its back to the ceiling) hung `gap` below the ceiling's centre, and a closed 0.5 m box standing
// on the floor.
GltfBuilder roomWithPanel(float gap) {
  GltfBuilder b;
  auto place = [&](const MeshData& m, const char* name) {
    b.addNode({{"mesh", b.addMesh({m})}, {"name", name}});
  };
  place(rectangle({0, 0, 0}, {1.0f, 0, 0}, {0, 0, -1.0f}), "floor");
  place(rectangle({0, 2, 0}, {1.0f, 0, 0}, {0, 0, 1.0f}), "ceiling");
  place(rectangle({-1.0f, 1, 0}, {0, 1.05f, 0}, {0, 0, 1.05f}), "west");
  place(rectangle({1.0f, 1, 0}, {0, 0, 1.05f}, {0, 1.05f, 0}), "east");
  place(rectangle({0, 1, -1.0f}, {1.05f, 0, 0}, {0, 1.05f, 0}), "north");
  place(rectangle({0, 1, 1.0f}, {0, 1.05f, 0}, {1.05f, 0, 0}), "south");
  place(rectangle({0, 2.0f - gap, 0}, {0.5f, 0, 0}, {0, 0, 0.5f}), "panel");
  place(box({0.3f, -0.05f, 0.3f}, {0.8f, 0.5f, 0.8f}), "box");
  addPointLight(b, 20.0, {-0.4f, 1.0f, -0.4f});
  return b;
}

// The ceiling above a panel hung 2 cm below it sees the panel's back in nearly every direction,
// yet it is not inside anything: it is dark in the scene and must stay dark, not be refilled from
// the lit ceiling around (the bright band a camera sees through the gap). The floor under the
// closed box is inside it and still refilled.
TEST(PostValidity, CeilingAboveAPanelInAGapKeepsItsDarkValue) {
  const Scene scene = loadBuilt(roomWithPanel(0.02f), "post_gap");
  const std::uint32_t ceiling = instanceNamed(scene, "ceiling");
  const std::uint32_t floor = instanceNamed(scene, "floor");
  const Baked b = bakeAndClean(scene, 20.0f, quickBake(32, 3));
  double gapSum = 0.0, litSum = 0.0;
  int gapTexels = 0, gapValid = 0, litTexels = 0, underBox = 0, underBoxValid = 0;
  for (std::size_t p = 0; p < b.result.samples.size(); ++p) {
    const TexelSamples& s = b.result.samples[p];
    const LightmapPage& page = b.result.pages[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) continue;
      const std::uint32_t instance =
          scene.triangleInstance[static_cast<std::size_t>(s.triangle[i])];
      const glm::vec3 at = s.position[i];
      if (instance == ceiling) {
        // Well inside the panel's footprint (10 cm from its edges), or well outside it.
        if (std::abs(at.x) < 0.4f && std::abs(at.z) < 0.4f) {
          ++gapTexels;
          gapValid += page.valid[i];
          gapSum += luminance(page.irradianceOverPi[i]);
        } else if (std::abs(at.x) > 0.6f || std::abs(at.z) > 0.6f) {
          ++litTexels;
          litSum += luminance(page.irradianceOverPi[i]);
        }
      } else if (instance == floor && at.x > 0.35f && at.x < 0.75f && at.z > 0.35f &&
                 at.z < 0.75f) {
        ++underBox;
        underBoxValid += page.valid[i];
      }
    }
  }
  ASSERT_GT(gapTexels, 100);
  ASSERT_GT(litTexels, 100);
  ASSERT_GT(underBox, 30);
  const double gapMean = gapSum / gapTexels, litMean = litSum / litTexels;
  std::cout << "[ measured ] ceiling E/pi: above the panel " << gapMean << " (" << gapValid
            << " of " << gapTexels << " texels valid), around it " << litMean
            << "; floor under the box: " << underBoxValid << " of " << underBox << " valid\n";
  EXPECT_EQ(gapValid, gapTexels);
  // Light reaches the band only through the 2 cm gap, after bounces: a few percent at most.
  EXPECT_LT(gapMean, 0.05 * litMean);
  EXPECT_EQ(underBoxValid, 0);
}

// A 2 m box standing on (and through) a 4 m floor: 80 x 80 floor texels lie under it, most
// more than the refill's reach from the nearest valid texel, so they fill over several passes.
TEST(PostValidity, LargeInvalidRegionIsRefilledFromItsChart) {
  GltfBuilder builder;
  builder.addNode({{"mesh", builder.addMesh({rectangle({0, 0, 0}, {2, 0, 0}, {0, 0, -2})})},
                   {"name", "floor"}});
  builder.addNode({{"mesh", builder.addMesh({box({-1, -0.1f, -1}, {1, 1, 1})})}});
  const Scene scene = loadBuilt(builder, "post_refill");
  const std::uint32_t floor = instanceNamed(scene, "floor");
  BakeOptions o = quickBake(4, 0);
  o.skyRadiance = glm::vec3(1.0f);
  const Baked b = bakeAndClean(scene, 40.0f, o);
  EXPECT_GT(b.post.invalidTexels, 5000u);
  EXPECT_EQ(b.post.refilledTexels, b.post.invalidTexels);
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  forFloorTexels(scene, b, floor, [&](std::size_t p, std::size_t i, const glm::vec3&) {
    if (!b.result.pages[p].valid[i]) return;
    lo = std::min(lo, luminance(b.result.pages[p].irradianceOverPi[i]));
    hi = std::max(hi, luminance(b.result.pages[p].irradianceOverPi[i]));
  });
  int under = 0;
  forFloorTexels(scene, b, floor, [&](std::size_t p, std::size_t i, const glm::vec3& at) {
    if (std::abs(at.x) > 0.9f || std::abs(at.z) > 0.9f) return;
    ++under;
    EXPECT_EQ(b.result.pages[p].valid[i], 0);
    const double value = luminance(b.result.pages[p].irradianceOverPi[i]);
    EXPECT_GE(value, lo * 0.999);
    EXPECT_LE(value, hi * 1.001);
  });
  EXPECT_GT(under, 5000);
}

// A wall standing on the far edge of a floor under the sky, every texel of its chart inside
// geometry (as a face buried in a level's brushes is): with no valid texel in their chart, its
// texels take the light of the floor they touch rather than staying black.
TEST(PostValidity, ChartWithoutValidTexelsBorrowsFromTheChartItTouches) {
  MeshData floor = rectangle({0, 0, 0}, {1, 0, 0}, {0, 0, -1});
  MeshData wall = rectangle({0, 1, -1}, {1, 0, 0}, {0, 1, 0});  // faces +z, over the floor
  const auto base = static_cast<std::uint32_t>(floor.positions.size());
  floor.positions.insert(floor.positions.end(), wall.positions.begin(), wall.positions.end());
  floor.normals.insert(floor.normals.end(), wall.normals.begin(), wall.normals.end());
  for (std::uint32_t i : wall.indices) floor.indices.push_back(base + i);
  GltfBuilder builder;
  builder.addNode({{"mesh", builder.addMesh({floor})}});
  const Scene scene = loadBuilt(builder, "post_buried");
  BakeOptions o = quickBake(32, 0);
  o.skyRadiance = glm::vec3(1.0f);
  UnwrapOptions uo;
  uo.texelsPerUnit = 8.0f;
  const Atlas atlas = pack(scene, unwrap(scene, uo), PackOptions{});
  BakeResult result = bake(scene, atlas, o);
  // The wall as if buried: black, every ray seeing back faces.
  int wallTexels = 0;
  for (std::size_t p = 0; p < result.pages.size(); ++p)
    for (std::size_t i = 0; i < result.samples[p].triangle.size(); ++i)
      if (result.samples[p].triangle[i] >= 0 && result.samples[p].position[i].y > 1e-4f) {
        result.pages[p].backfaceFraction[i] = 1.0f;
        result.pages[p].irradianceOverPi[i] = result.pages[p].sampledOverPi[i] = glm::vec3(0.0f);
        ++wallTexels;
      }
  PostOptions plain;
  plain.denoise = false;
  const PostStats stats = cleanLightmaps(scene, atlas, result, plain);
  double floorSum = 0.0, wallMin = std::numeric_limits<double>::infinity();
  int floorTexels = 0;
  for (std::size_t p = 0; p < result.pages.size(); ++p) {
    const TexelSamples& s = result.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) continue;
      const double value = luminance(result.pages[p].irradianceOverPi[i]);
      if (s.position[i].y < 1e-4f) {
        floorSum += value;
        ++floorTexels;
        continue;
      }
      EXPECT_EQ(result.pages[p].valid[i], 0);
      wallMin = std::min(wallMin, value);
    }
  }
  ASSERT_GT(floorTexels, 100);
  ASSERT_GT(wallTexels, 100);
  EXPECT_GE(stats.invalidTexels, static_cast<std::uint64_t>(wallTexels));
  EXPECT_EQ(stats.borrowedTexels, static_cast<std::uint64_t>(wallTexels));
  // Nothing of the wall is left black: its texels hold floor light, which is at least that of
  // the floor's darkest row (by the wall, which hides half the sky from it).
  EXPECT_GT(wallMin, 0.2 * floorSum / floorTexels);
}

TEST(PostValidity, BadToleranceIsAnError) {
  const Scene scene = loadBuilt(makeQuadScene(), "post_bad");
  UnwrapOptions uo;
  uo.texelsPerUnit = 4.0f;
  const Atlas atlas = pack(scene, unwrap(scene, uo), PackOptions{});
  BakeResult result = bake(scene, atlas, quickBake(1, 0));
  for (float bad : {-0.1f, 1.5f, std::numeric_limits<float>::quiet_NaN()}) {
    PostOptions o;
    o.backfaceTolerance = bad;
    EXPECT_THROW(cleanLightmaps(scene, atlas, result, o), Error);
  }
}

// A floating cube (flat faces: a chart each) over a floor, under a point light and a sky.
GltfBuilder cubeOverFloor() {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({rectangle({0, 0, 0}, {2, 0, 0}, {0, 0, -2})})}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.4f, glm::vec3(0.3f, 0.8f, -0.2f))})}});
  addPointLight(b, 10.0, {1.0f, 2.0f, 1.0f});
  return b;
}

// Bilinear lookups all along every triangle edge: each must lie within the values of its own
// chart's texels around it (never black, never another chart's light).
void expectEdgeLookupsStayInTheirChart(const Scene& scene, const Baked& b, int& outside,
                                       int& lookups) {
  outside = lookups = 0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const std::int32_t chart = b.atlas.charts.chartOfTriangle[t];
    if (chart < 0) continue;
    const int p = b.atlas.uvs.trianglePage.empty() ? 0 : b.atlas.uvs.trianglePage[t];
    const LightmapPage& page = b.result.pages[static_cast<std::size_t>(p)];
    const TexelSamples& s = b.result.samples[static_cast<std::size_t>(p)];
    const glm::dvec2 size(page.width, page.height);
    for (int e = 0; e < 3; ++e) {
      const glm::dvec2 a = glm::dvec2(b.atlas.uvs.cornerUVs[3 * t + e]) * size;
      const glm::dvec2 c = glm::dvec2(b.atlas.uvs.cornerUVs[3 * t + (e + 1) % 3]) * size;
      for (int k = 0; k <= 32; ++k) {
        const glm::dvec2 uv = a + (c - a) * (k / 32.0);
        const double value = luminance(glm::vec3(bilinear(page, uv)));
        double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
        const int cx = static_cast<int>(std::floor(uv.x)), cy = static_cast<int>(std::floor(uv.y));
        for (int y = cy - 2; y <= cy + 2; ++y)
          for (int x = cx - 2; x <= cx + 2; ++x) {
            if (x < 0 || y < 0 || x >= page.width || y >= page.height) continue;
            const std::size_t i = static_cast<std::size_t>(y) * page.width + x;
            if (s.triangle[i] < 0 ||
                b.atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])] != chart)
              continue;
            lo = std::min(lo, luminance(page.irradianceOverPi[i]));
            hi = std::max(hi, luminance(page.irradianceOverPi[i]));
          }
        ++lookups;
        if (!(value > 0.0 && value >= lo * (1 - 1e-4) - 1e-9 && value <= hi * (1 + 1e-4) + 1e-9))
          ++outside;
      }
    }
  }
}

TEST(PostDilation, EdgeLookupsReadTheirOwnChart) {
  const Scene scene = loadBuilt(cubeOverFloor(), "post_dilation");
  BakeOptions o = quickBake(16, 2);
  o.skyRadiance = glm::vec3(0.5f);
  o.aoDistance = 0.5f;
  const Baked b = bakeAndClean(scene, 20.0f, o);
  EXPECT_GT(b.post.dilatedTexels, 0u);
  int outside = 0, lookups = 0;
  expectEdgeLookupsStayInTheirChart(scene, b, outside, lookups);
  EXPECT_GT(lookups, 1000);
  EXPECT_EQ(outside, 0) << "of " << lookups << " lookups";
  // Every texel of the page holds a value from a chart, for the indirect part and AO too.
  const LightmapPage& page = b.result.pages[0];
  for (std::size_t i = 0; i < page.irradianceOverPi.size(); ++i) {
    ASSERT_GT(luminance(page.irradianceOverPi[i]), 0.0) << "texel " << i;
    ASSERT_GE(luminance(page.irradianceOverPi[i]), luminance(page.sampledOverPi[i]) * 0.999);
    ASSERT_LT(page.ambientOcclusion[i], 1.0f + 1e-6f);
  }

  // Without dilation the same lookups read black padding: the check above means something.
  PostOptions off;
  off.dilate = false;
  const Baked raw = bakeAndClean(scene, 20.0f, o, off);
  expectEdgeLookupsStayInTheirChart(scene, raw, outside, lookups);
  EXPECT_GT(outside, 100);
}

// The relative step between bilinear lookups on the two sides of every edge two charts share,
// measured here independently of the library: the largest over 20 points per edge, relative to
// the mean of the two sides or `floor`, whichever is larger.
double largestSeamStep(const Scene& scene, const Baked& b, int& seams, double floor = 1e-9,
                       std::uint32_t instance = std::numeric_limits<std::uint32_t>::max()) {
  double largest = 0.0;
  seams = 0;
  auto uvOf = [&](std::size_t t, int k) {
    const int p = b.atlas.uvs.trianglePage.empty() ? 0 : b.atlas.uvs.trianglePage[t];
    return glm::dvec2(b.atlas.uvs.cornerUVs[3 * t + k]) *
           glm::dvec2(b.atlas.pages[p].width, b.atlas.pages[p].height);
  };
  auto pageOf = [&](std::size_t t) -> const LightmapPage& {
    return b.result.pages[b.atlas.uvs.trianglePage.empty() ? 0 : b.atlas.uvs.trianglePage[t]];
  };
  for (std::size_t t = 0; t < scene.triangles.size(); ++t)
    for (std::size_t n = t + 1; n < scene.triangles.size(); ++n) {
      if (b.atlas.charts.chartOfTriangle[t] == b.atlas.charts.chartOfTriangle[n]) continue;
      if (instance != std::numeric_limits<std::uint32_t>::max() &&
          (scene.triangleInstance[t] != instance || scene.triangleInstance[n] != instance))
        continue;
      // Corners at the same position: a shared edge when there are two.
      int ct[2], cn[2], shared = 0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          if (shared < 2 &&
              scene.positions[scene.triangles[t][i]] == scene.positions[scene.triangles[n][j]]) {
            ct[shared] = i;
            cn[shared] = j;
            ++shared;
          }
      if (shared != 2) continue;
      ++seams;
      for (int k = 1; k < 20; ++k) {
        const double f = k / 20.0;
        const double a = luminance(
            glm::vec3(bilinear(pageOf(t), uvOf(t, ct[0]) + f * (uvOf(t, ct[1]) - uvOf(t, ct[0])))));
        const double c = luminance(
            glm::vec3(bilinear(pageOf(n), uvOf(n, cn[0]) + f * (uvOf(n, cn[1]) - uvOf(n, cn[0])))));
        largest = std::max(largest, std::abs(a - c) / std::max(0.5 * (a + c), floor));
      }
    }
  return largest;
}

// A cube with smooth normals (each corner's normal points away from the centre): six planar
// charts meeting along twelve edges of one smooth surface, lit unevenly by a point light.
GltfBuilder smoothCube() {
  GltfBuilder b;
  MeshData cube = makeCube(0.5f);
  for (std::size_t i = 0; i < cube.positions.size(); ++i)
    cube.normals[i] = glm::normalize(cube.positions[i]);
  b.addNode({{"mesh", b.addMesh({cube})}});
  addPointLight(b, 5.0, {0.9f, 1.4f, 0.6f});
  return b;
}

TEST(PostSeams, SmoothCubeEdgesAgreeAfterStitching) {
  const Scene scene = loadBuilt(smoothCube(), "post_seams_cube");
  BakeOptions o = quickBake(16, 0);
  o.skyRadiance = glm::vec3(0.2f);
  PostOptions unstitched;
  unstitched.stitchSeams = false;
  const Baked raw = bakeAndClean(scene, 16.0f, o, unstitched);
  int seams = 0;
  const double before = largestSeamStep(scene, raw, seams);
  EXPECT_EQ(seams, 12);
  EXPECT_EQ(raw.post.seamEdges, 12u);
  EXPECT_GT(before, 0.05);
  EXPECT_NEAR(raw.post.seamStepMaxAfter, raw.post.seamStepMaxBefore, 1e-12);

  const Baked b = bakeAndClean(scene, 16.0f, o);
  EXPECT_EQ(b.post.seamEdges, 12u);
  EXPECT_NEAR(b.post.seamStepMaxBefore, raw.post.seamStepMaxBefore, 1e-9);
  EXPECT_LE(b.post.seamStepMaxAfter, 0.01);
  EXPECT_LT(b.post.seamStepMeanAfter, 0.1 * b.post.seamStepMeanBefore);
  EXPECT_LE(largestSeamStep(scene, b, seams), 0.01);
}

// A 6 m x 1 m floor under a point light on pages of at most 32 texels: the packer cuts it into
// charts along straight lines, so the floor has seams in the middle of its light.
TEST(PostSeams, FloorCutByThePackerIsContinuous) {
  GltfBuilder builder;
  MeshData floor = gridPlane(12, 2, 0.5f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(3.0f, 0.0f, 0.5f);
  builder.addNode({{"mesh", builder.addMesh({floor})}});
  addPointLight(builder, 10.0, {0.2f, 1.0f, 0.1f});
  const Scene scene = loadBuilt(builder, "post_seams_floor");
  PackOptions small;
  small.maxSize = 32;
  small.maxPages = 64;
  const Baked b = bakeAndClean(scene, 16.0f, quickBake(1, 0), {}, small);
  ASSERT_GT(b.atlas.charts.charts.size(), 2u);
  EXPECT_GT(b.post.seamEdges, 2u);
  EXPECT_GT(b.post.seamStepMaxBefore, 0.02);
  EXPECT_LE(b.post.seamStepMaxAfter, 0.01);
  int seams = 0;
  EXPECT_LE(largestSeamStep(scene, b, seams), 0.01);
  EXPECT_GT(seams, 2);
}

// The same floor under the sky with a slab lying 3 cm over its middle half: under the slab the
// light falls to a small fraction of the open floor's, noisy, with texels the solve drives
// negative. Steps there are judged relative to the light there and must close as well as in the
// open (the clean-up as first merged left 3% here: held texels were never let go, and in
// absolute terms the pull towards the baked values won in the dark).
TEST(PostSeams, SeamsInDimLightCloseToo) {
  GltfBuilder builder;
  MeshData floor = gridPlane(12, 2, 0.5f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(3.0f, 0.0f, 0.5f);
  builder.addNode({{"mesh", builder.addMesh({floor})}});
  builder.addNode({{"mesh", builder.addMesh({box({-1.5f, 0.03f, -0.7f}, {1.5f, 0.2f, 0.7f})})}});
  const Scene scene = loadBuilt(builder, "post_seams_dim");
  PackOptions small;
  small.maxSize = 32;
  small.maxPages = 64;
  BakeOptions o = quickBake(4, 1);
  o.skyRadiance = glm::vec3(1.0f);
  PostOptions plain;
  plain.denoise = false;
  const Baked b = bakeAndClean(scene, 24.0f, o, plain, small);
  ASSERT_GT(b.post.seamEdges, 2u);
  EXPECT_GT(b.post.seamStepMaxBefore, 0.02);
  EXPECT_LE(b.post.seamStepMaxAfter, 0.01);
  // Measured here on every seam point whose light is at least a thousandth of the floor's mean.
  double mean = 0.0;
  int count = 0;
  for (const LightmapPage& page : b.result.pages)
    for (std::size_t i = 0; i < page.covered.size(); ++i)
      if (page.covered[i]) mean += luminance(page.irradianceOverPi[i]), ++count;
  mean /= std::max(count, 1);
  int seams = 0;
  EXPECT_LE(largestSeamStep(scene, b, seams, 1e-3 * mean, 0), 0.01);  // the floor's seams
  EXPECT_GT(seams, 2);
}

TEST(PostDeterminism, SameBytesForAnyThreadCount) {
  const Scene scene = loadBuilt(twoRooms(), "post_threads");
  UnwrapOptions uo;
  uo.texelsPerUnit = 10.0f;
  const Atlas atlas = pack(scene, unwrap(scene, uo), PackOptions{});
  auto run = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    BakeResult result = bake(scene, atlas, quickBake());
    cleanLightmaps(scene, atlas, result);
    return result;
  };
  const BakeResult one = run(1), two = run(2);
  ASSERT_EQ(one.pages.size(), two.pages.size());
  for (std::size_t p = 0; p < one.pages.size(); ++p) {
    EXPECT_EQ(one.pages[p].irradianceOverPi, two.pages[p].irradianceOverPi);
    EXPECT_EQ(one.pages[p].sampledOverPi, two.pages[p].sampledOverPi);
    EXPECT_EQ(one.pages[p].valid, two.pages[p].valid);
    EXPECT_EQ(one.samples[p].position, two.samples[p].position);
  }
}

}  // namespace
}  // namespace lightbake::test

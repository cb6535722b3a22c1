// Direct light from punctual lights against the formulas of KHR_lights_punctual: a point light
// over a plane, a spot's cone and range falloff, a directional light and the shadow of a box.
// Each texel holds E/pi; with one sample per texel the value at the texel's sample point is
// exact, so the tolerances only cover float rounding.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <limits>
#include <map>

#include <cmath>
#include <glm/gtc/quaternion.hpp>

#include <ImfRgbaFile.h>

#include <lightbake/bake.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/io.h>

#include "bake_test_util.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A 20 m x 20 m floor (y = 0, facing up, centred on the origin).
GltfBuilder floorScene() {
  GltfBuilder b;
  MeshData floor = gridPlane(10, 10, 2.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(10.0f, 0.0f, 10.0f);
  b.addNode({{"mesh", b.addMesh({floor})}});
  return b;
}

// The floor lit by a 100 cd point light 1 m above its centre.
Scene litFloor() {
  GltfBuilder b = floorScene();
  addLight(b, {{"type", "point"}, {"intensity", 100.0}}, {{"translation", {0.0, 1.0, 0.0}}});
  return loadBuilt(b);
}

// The floor plus a wall 200 m long (x), 2 m high, in the plane z = -10 (the floor's far edge),
// facing +Z: long enough to count as infinite for texels near x = 0.
GltfBuilder floorAndWall() {
  GltfBuilder b = floorScene();
  MeshData wall;
  wall.positions = {{-100, 0, -10}, {100, 0, -10}, {100, 2, -10}, {-100, 2, -10}};
  wall.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  wall.indices = {0, 1, 2, 0, 2, 3};
  b.addNode({{"mesh", b.addMesh({wall})}});
  return b;
}

// The cosine-weighted share of the sky an upward point at distance d from that wall sees, averaged
// over the 2 m band `band` (texel centres spread over it).
double skyViewOfBand(int band) {
  double view = 0.0;
  for (int k = 0; k < 16; ++k) {
    const double d = band * 2.0 + (k + 0.5) / 8.0;
    view += (1.0 - 0.5 * (1.0 - d / std::sqrt(d * d + 4.0))) / 16.0;
  }
  return view;
}

// The node rotation that turns a light's -Z onto -Y (pointing straight down).
const nlohmann::json kPointDown = {-0.70710678, 0.0, 0.0, 0.70710678};

const glm::vec3 kUp(0.0f, 1.0f, 0.0f);

// Bakes `scene` at 8 texels/m with 1 thread and with 2: the same bytes in every page.
void expectSameBytesForOneAndTwoThreads(const Scene& scene, BakeOptions options) {
  options.threads = 1;
  const Baked one = bakeScene(scene, 8.0f, options);
  options.threads = 2;
  const Baked two = bakeScene(scene, 8.0f, options);
  ASSERT_EQ(one.result.pages.size(), two.result.pages.size());
  for (std::size_t p = 0; p < one.result.pages.size(); ++p) {
    const auto& a = one.result.pages[p].irradianceOverPi;
    const auto& c = two.result.pages[p].irradianceOverPi;
    ASSERT_EQ(a.size(), c.size());
    EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size() * sizeof(glm::vec3)), 0);
  }
  EXPECT_GT(one.result.stats.shadowRays + one.result.stats.pathRays, 0u);
}

TEST(Bake, PointLightOverPlaneIsInverseSquareTimesCosine) {
  GltfBuilder b = floorScene();
  const double intensity = 100.0, h = 2.0;
  addLight(b, {{"type", "point"}, {"intensity", intensity}, {"color", {1.0, 0.5, 0.25}}},
           {{"translation", {1.0, h, -2.0}}});
  const Scene scene = loadBuilt(b);
  const Baked baked = bakeScene(scene, 4.0f);
  const glm::dvec3 light(1.0, h, -2.0);
  const int n = forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    const glm::dvec3 d = light - glm::dvec3(p);
    const double r = glm::length(d);
    const double expected = intensity * (d.y / r) / (kPi * r * r);  // E cos(theta) / (pi r^2)
    EXPECT_NEAR(value.r, expected, 1e-4 * expected) << "at " << p.x << ", " << p.z;
    EXPECT_NEAR(value.g, 0.5 * expected, 1e-4 * expected);
    EXPECT_NEAR(value.b, 0.25 * expected, 1e-4 * expected);
  });
  EXPECT_GT(n, 5000);  // 80 x 80 texels
  // Under the light E/pi = I / (pi h^2); the texel's sample is within half a texel diagonal
  // (0.18 m) of the point, where cos^3 falls by at most 1.2%.
  const float peak = static_cast<float>(intensity / (kPi * h * h));
  expectTexelAt(scene, baked, {1.0f, 0.0f, -2.0f}, kUp, glm::vec3(1.0f, 0.5f, 0.25f) * peak,
                0.012f * peak);
}

// Normals that disagree with the winding (a floor facing up whose vertex normals point down, as
// some exporters write): the shading normal is mirrored to the front, so the floor is lit as if
// its normals were right, rather than baking black.
TEST(Bake, ShadingNormalsBehindTheFaceAreMirroredToTheFront) {
  GltfBuilder b;
  MeshData floor = gridPlane(10, 10, 2.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(10.0f, 0.0f, 10.0f);
  for (glm::vec3& n : floor.normals) n = glm::vec3(0.0f, -1.0f, 0.0f);
  b.addNode({{"mesh", b.addMesh({floor})}});
  const double intensity = 100.0, h = 2.0;
  addLight(b, {{"type", "point"}, {"intensity", intensity}}, {{"translation", {1.0, h, -2.0}}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;
  options.samples = 4;
  options.bounces = 0;
  options.skyRadiance = glm::vec3(1.0f);  // an open plane under a constant sky reads exactly 1
  const Baked baked = bakeScene(scene, 4.0f, options);
  const glm::dvec3 light(1.0, h, -2.0);
  const int n = forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    const glm::dvec3 d = light - glm::dvec3(p);
    const double r = glm::length(d);
    const double expected = 1.0 + intensity * (d.y / r) / (kPi * r * r);
    EXPECT_NEAR(value.r, expected, 1e-4 * expected) << "at " << p.x << ", " << p.z;
  });
  EXPECT_GT(n, 5000);
}

TEST(Bake, SpotConeAndRangeFalloffFollowTheSpec) {
  GltfBuilder b = floorScene();
  const double intensity = 500.0, h = 3.0, inner = 0.3, outer = 0.6, range = 8.0;
  addLight(b,
           {{"type", "spot"},
            {"intensity", intensity},
            {"range", range},
            {"spot", {{"innerConeAngle", inner}, {"outerConeAngle", outer}}}},
           {{"translation", {0.0, h, 0.0}}, {"rotation", kPointDown}});
  const Scene scene = loadBuilt(b);
  const Baked baked = bakeScene(scene, 4.0f);
  const glm::dvec3 light(0.0, h, 0.0);
  int lit = 0, dark = 0;
  forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    const glm::dvec3 d = light - glm::dvec3(p);
    const double r = glm::length(d);
    // KHR_lights_punctual: angular attenuation from the cone, squared; range falloff
    // clamp(1 - (r/range)^4, 0, 1) / r^2.
    const double cd = d.y / r;  // cosine between the spot axis (down) and the ray to p
    const double scale = 1.0 / std::max(0.001, std::cos(inner) - std::cos(outer));
    const double angular = std::clamp(cd * scale - std::cos(outer) * scale, 0.0, 1.0);
    const double rangeFalloff = std::clamp(1.0 - std::pow(r / range, 4.0), 0.0, 1.0);
    const double expected = intensity * angular * angular * rangeFalloff / (r * r) * cd / kPi;
    EXPECT_NEAR(value.r, expected, 1e-4 * expected + 1e-7) << "at " << p.x << ", " << p.z;
    (expected > 0 ? lit : dark) += 1;
  });
  EXPECT_GT(lit, 100);   // inside the cone
  EXPECT_GT(dark, 100);  // outside it
  // Beyond the range (8 m) and outside the cone: nothing.
  expectTexelAt(scene, baked, {9.0f, 0.0f, 0.0f}, kUp, glm::vec3(0.0f), 0.0f);
}

TEST(Bake, DirectionalLightAndTheShadowOfABox) {
  GltfBuilder b = floorScene();
  // A 2 m cube floating with its bottom at y = 1, centred over the origin.
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 2.0f, 0.0f))})}});
  const double lux = 1000.0;
  // Tilted 30 degrees from straight down, towards +X: the light travels along
  // (sin 30, -cos 30, 0).
  const double tilt = 30.0 * kPi / 180.0;
  const glm::dvec3 travel(std::sin(tilt), -std::cos(tilt), 0.0);
  // The rotation about Z that turns the light's -Z... first -Z onto -Y (kPointDown), then -Y
  // by the tilt towards +X (a positive turn about +Z moves -Y towards +X).
  const glm::dquat down(0.70710678, -0.70710678, 0.0, 0.0);  // w, x, y, z
  const glm::dquat lean = glm::angleAxis(tilt, glm::dvec3(0, 0, 1));
  const glm::dquat q = lean * down;
  ASSERT_NEAR(glm::length(q * glm::dvec3(0, 0, -1) - travel), 0.0, 1e-6);
  addLight(b, {{"type", "directional"}, {"intensity", lux}}, {{"rotation", {q.x, q.y, q.z, q.w}}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.lights.size(), 1u);
  ASSERT_NEAR(glm::length(glm::dvec3(scene.lights[0].direction) - travel), 0.0, 1e-5);
  const Baked baked = bakeScene(scene, 8.0f);
  const double full = lux * std::cos(tilt) / kPi;
  int lit = 0, shadowed = 0;
  forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    // Follow the light back up from p: blocked when the ray meets the cube (x, z in [-1, 1],
    // y in [1, 3]). Texels within 0.2 m of the shadow's edge (the box grown or shrunk by that
    // much disagree) are left out: a texel's sample may sit anywhere in it.
    auto meets = [&](double grow) {
      const glm::dvec3 lo(-1 - grow, 1 - grow, -1 - grow), hi(1 + grow, 3 + grow, 1 + grow);
      const glm::dvec3 o(p), d = -travel;
      double tMin = 0.0, tMax = 1e9;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-12) {
          if (o[a] < lo[a] || o[a] > hi[a]) return false;
          continue;
        }
        double t0 = (lo[a] - o[a]) / d[a], t1 = (hi[a] - o[a]) / d[a];
        if (t0 > t1) std::swap(t0, t1);
        tMin = std::max(tMin, t0);
        tMax = std::min(tMax, t1);
      }
      return tMin <= tMax;
    };
    const bool blocked = meets(-0.2);
    const bool nearEdge = blocked != meets(0.2);
    if (nearEdge) return;
    if (blocked) {
      EXPECT_EQ(value.r, 0.0f) << "lit inside the shadow at " << p.x << ", " << p.z;
      ++shadowed;
    } else {
      EXPECT_NEAR(value.r, full, 1e-4 * full) << "at " << p.x << ", " << p.z;
      ++lit;
    }
  });
  EXPECT_GT(shadowed, 50);
  EXPECT_GT(lit, 5000);
  // The middle of the shadow (the box's centre followed down the light) is black; the open
  // floor gets lux cos(30) / pi.
  expectTexelAt(scene, baked, {static_cast<float>(2.0 * std::tan(tilt)), 0.0f, 0.0f}, kUp,
                glm::vec3(0.0f), 0.0f);
  expectTexelAt(scene, baked, {-5.0f, 0.0f, 5.0f}, kUp, glm::vec3(static_cast<float>(full)),
                static_cast<float>(1e-4 * full));
}

TEST(Bake, LightBelowASingleSidedFloorGivesNothing) {
  GltfBuilder b = floorScene();
  addLight(b, {{"type", "point"}, {"intensity", 100.0}}, {{"translation", {0.0, -1.0, 0.0}}});
  const Scene scene = loadBuilt(b);
  const Baked baked = bakeScene(scene, 2.0f);
  forEachTexelOn(baked, kFloor, [&](const glm::vec3&, const glm::vec3& value) {
    EXPECT_EQ(value, glm::vec3(0.0f));
  });
  expectTexelAt(scene, baked, {0.0f, 0.0f, 0.0f}, kUp, glm::vec3(0.0f), 0.0f);
}

// A bake that can only give black says so; one with a light, an emitter or a sky does not.
TEST(Bake, NothingThatGivesLightIsAWarning) {
  const Scene dark = loadBuilt(floorScene());
  const Baked unlit = bakeScene(dark, 2.0f);
  ASSERT_EQ(unlit.result.warnings.size(), 1u);
  EXPECT_NE(unlit.result.warnings[0].find("nothing gives light"), std::string::npos);
  BakeOptions sky = directOnly();
  sky.skyRadiance = glm::vec3(1.0f);
  EXPECT_TRUE(bakeScene(dark, 2.0f, sky).result.warnings.empty());
  EXPECT_TRUE(bakeScene(litFloor(), 2.0f).result.warnings.empty());
}

// A non-finite size, distance or budget would reach Embree as a ray with inf or NaN coordinates
// (an inf light radius trips its ray.valid() assertion): bake refuses each before tracing.
TEST(Bake, NonFiniteOptionsAreRefused) {
  const Scene scene = litFloor();
  const Atlas atlas = packAt(scene, 2.0f);
  const float inf = std::numeric_limits<float>::infinity(), nan = std::nanf("");
  const std::vector<std::pair<const char*, std::function<void(BakeOptions&)>>> cases{
      {"lightRadiusOverride", [&](BakeOptions& o) { o.lightRadiusOverride = inf; }},
      {"lightRadiusOverride", [&](BakeOptions& o) { o.lightRadiusOverride = nan; }},
      {"sunAngleOverrideDegrees", [&](BakeOptions& o) { o.sunAngleOverrideDegrees = nan; }},
      {"timeBudgetSeconds", [&](BakeOptions& o) { o.timeBudgetSeconds = nan; }},
      {"timeBudgetSeconds", [&](BakeOptions& o) { o.timeBudgetSeconds = inf; }},
      {"aoDistance", [&](BakeOptions& o) { o.aoDistance = inf; }},
      {"aoDistance", [&](BakeOptions& o) { o.aoDistance = nan; }},
      {"skyRadiance", [&](BakeOptions& o) { o.skyRadiance = glm::vec3(1.0f, inf, 1.0f); }},
      {"skyRadiance", [&](BakeOptions& o) { o.skyRadiance = glm::vec3(nan); }},
  };
  for (const auto& [name, set] : cases) {
    BakeOptions options = directOnly();
    set(options);
    try {
      bake(scene, atlas, options);
      ADD_FAILURE() << name << " not finite was accepted";
    } catch (const OptionsError& e) {
      EXPECT_EQ(e.option, std::string("BakeOptions::") + name);
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  BakeOptions finite = directOnly();
  finite.lightRadiusOverride = 0.1f;
  EXPECT_NO_THROW(bake(scene, atlas, finite));
}

// Options that cannot work throw OptionsError naming the BakeOptions field; an atlas packed from
// another scene is a caller's bug, a CheckFailure.
TEST(Bake, ImpossibleOptionsNameTheirFieldAndAForeignAtlasIsACheck) {
  const Scene scene = litFloor();
  const Atlas atlas = packAt(scene, 2.0f);
  const std::vector<std::pair<const char*, std::function<void(BakeOptions&)>>> cases{
      {"BakeOptions::samples", [](BakeOptions& o) { o.samples = 0; }},
      {"BakeOptions::bounces", [](BakeOptions& o) { o.bounces = -2; }},
      {"BakeOptions::supersample", [](BakeOptions& o) { o.supersample = 0; }},
      {"BakeOptions::supersample", [](BakeOptions& o) { o.supersample = 17; }},
      {"BakeOptions::aoDistance", [](BakeOptions& o) { o.aoDistance = -1.0f; }},
      {"BakeOptions::timeBudgetSeconds", [](BakeOptions& o) { o.timeBudgetSeconds = -1.0; }},
      {"BakeOptions::skyRadiance", [](BakeOptions& o) { o.skyRadiance.g = -0.5f; }},
  };
  for (const auto& [field, set] : cases) {
    BakeOptions options = directOnly();
    set(options);
    try {
      bake(scene, atlas, options);
      ADD_FAILURE() << field << " was accepted";
    } catch (const OptionsError& e) {
      EXPECT_EQ(e.option, field);
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
  GltfBuilder two = floorScene();
  two.addNode({{"mesh", two.addMesh({makeCube(1.0f, glm::vec3(0.0f, 2.0f, 0.0f))})}});
  EXPECT_THROW(bake(loadBuilt(two), atlas, directOnly()), CheckFailure);
}

// bake() takes samplesPerTexel(options): samples rounded up to whole rounds of sub-samples.
TEST(Bake, SamplesAreRoundedUpToWholeRoundsOfSubSamples) {
  BakeOptions options = directOnly();
  options.samples = 3;
  options.supersample = 2;
  EXPECT_EQ(samplesPerTexel(options), 4);
  options.samples = 8;
  EXPECT_EQ(samplesPerTexel(options), 8);
  options.samples = 3;
  options.supersample = 1;
  EXPECT_EQ(samplesPerTexel(options), 3);
  options.samples = 5;
  options.supersample = 2;
  int wanted = 0;
  options.progress = [&](const BakeProgress& p) { wanted = p.samplesWanted; };
  const Baked baked = bakeScene(litFloor(), 2.0f, options);
  EXPECT_EQ(baked.result.stats.samples, 8);
  EXPECT_EQ(wanted, 8);
}

TEST(Bake, SameBytesForAnyThreadCount) {
  GltfBuilder b = floorScene();
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 2.0f, 0.0f))})}});
  addLight(b, {{"type", "point"}, {"intensity", 80.0}}, {{"translation", {2.0, 5.0, 1.0}}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;  // with bounces and several samples, so random streams matter
  options.samples = 8;
  expectSameBytesForOneAndTwoThreads(scene, options);
}

// A sun with a size gives the box's shadow a penumbra: texels between dark and lit appear
// around the edge, the umbra stays black and the open floor stays fully lit. A sun without one
// gives only black or fully lit texels.
TEST(Bake, SunWithASizeSoftensTheShadow) {
  GltfBuilder b = floorScene();
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 2.0f, 0.0f))})}});
  addLight(b,
           {{"type", "directional"},
            {"intensity", 1000.0},
            {"extras", {{"lightbake", {{"angularDiameter", 10.0}}}}}},
           {{"rotation", kPointDown}});
  const Scene scene = loadBuilt(b);
  ASSERT_NEAR(scene.lights[0].angularDiameterRadians, 10.0 * kPi / 180.0, 1e-6);
  const double full = 1000.0 / kPi;
  const double reach = 3.0 * std::tan(5.0 * kPi / 180.0);  // penumbra half-width from the edge
  for (bool soft : {true, false}) {
    BakeOptions options = directOnly();
    options.samples = 64;
    if (!soft) options.sunAngleOverrideDegrees = 0.0f;
    const Baked baked = bakeScene(scene, 8.0f, options);
    int between = 0;
    forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
      const double m = std::max(std::abs(p.x), std::abs(p.z));  // square shadow, edge at 1
      if (m < 1.0 - reach - 0.2) {
        EXPECT_EQ(value.r, 0.0f) << "umbra at " << p.x << ", " << p.z;
      }
      if (m > 1.0 + reach + 0.2) {
        EXPECT_NEAR(value.r, full, 1e-4 * full);
      }
      if (value.r > 0.05 * full && value.r < 0.95 * full) ++between;
    });
    if (soft)
      EXPECT_GT(between, 40);
    else
      EXPECT_EQ(between, 0);
    // Under the middle of the box: umbra either way; far from it: fully lit.
    expectTexelAt(scene, baked, {0.0f, 0.0f, 0.0f}, kUp, glm::vec3(0.0f), 0.0f);
    expectTexelAt(scene, baked, {6.0f, 0.0f, -6.0f}, kUp, glm::vec3(static_cast<float>(full)),
                  static_cast<float>(1e-4 * full));
  }
}

// Passes of any size add up to the same bytes; a time budget stops after whole passes, and the
// progress callback sees every pass.
TEST(Bake, PassesAndTimeBudget) {
  GltfBuilder b = floorScene();
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 2.0f, 0.0f))})}});
  addLight(b,
           {{"type", "point"}, {"intensity", 80.0}, {"extras", {{"lightbake", {{"radius", 0.5}}}}}},
           {{"translation", {2.0, 5.0, 1.0}}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;
  options.samples = 12;
  options.skyRadiance = glm::vec3(0.3f);
  std::vector<std::vector<glm::vec3>> results;
  for (int pass : {1, 5, 0, 12}) {
    options.samplesPerPass = pass;
    std::vector<int> reported;
    options.progress = [&](const BakeProgress& p) { reported.push_back(p.samplesDone); };
    const Baked baked = bakeScene(scene, 4.0f, options);
    EXPECT_EQ(baked.result.stats.samples, 12);
    ASSERT_FALSE(reported.empty());
    EXPECT_EQ(reported.back(), 12);
    EXPECT_TRUE(std::is_sorted(reported.begin(), reported.end()));
    if (pass == 5) {
      EXPECT_EQ(reported, (std::vector<int>{5, 10, 12}));
    }
    results.push_back(baked.result.pages[0].irradianceOverPi);
  }
  for (std::size_t k = 1; k < results.size(); ++k)
    EXPECT_EQ(
        std::memcmp(results[0].data(), results[k].data(), results[0].size() * sizeof(glm::vec3)), 0)
        << "pass size changed the result";
  options.samplesPerPass = 3;
  options.timeBudgetSeconds = 1e-9;  // spent after the first pass
  options.progress = nullptr;
  const Baked hurried = bakeScene(scene, 4.0f, options);
  EXPECT_EQ(hurried.result.stats.samples, 3);
}

// An alphaMode MASK occluder with a 2 x 2 checker of alpha 0 and 1 over the floor: under its
// opaque cells the floor is in shadow, under its cut-out cells it is lit.
TEST(Bake, AlphaMaskCutsShadows) {
  GltfBuilder b = floorScene();
  const std::vector<std::uint8_t> png =
      makePng(2, 2, {255, 255, 255, 255, 255, 255, 255, 0, 255, 255, 255, 0, 255, 255, 255, 255});
  const int image = b.addImage({{"uri", "data:image/png;base64," + base64Encode(png)}});
  const int texture = b.addTexture({{"source", image}});
  const int material =
      b.addMaterial({{"alphaMode", "MASK"},
                     {"alphaCutoff", 0.5},
                     {"doubleSided", true},
                     {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  // A 4 m square at y = 1 over x, z in [-2, 2]; UV (0,0) at (-2, -2), (1,1) at (2, 2).
  MeshData sheet;
  sheet.positions = {{-2, 1, -2}, {2, 1, -2}, {2, 1, 2}, {-2, 1, 2}};
  sheet.normals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
  sheet.uv0 = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  sheet.indices = {0, 2, 1, 0, 3, 2};
  sheet.material = material;
  b.addNode({{"mesh", b.addMesh({sheet})}});
  addLight(b, {{"type", "directional"}, {"intensity", 1000.0}}, {{"rotation", kPointDown}});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.materials[static_cast<std::size_t>(material)].alphaMode, AlphaMode::Mask);
  const Baked baked = bakeScene(scene, 8.0f);
  const double full = 1000.0 / kPi;
  int lit = 0, shadowed = 0;
  forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    // Under the sheet: its UV, and the checker cell (texel) centre nearest to it.
    const double u = (p.x + 2.0) / 4.0, v = (p.z + 2.0) / 4.0;
    if (u < 0 || u > 1 || v < 0 || v > 1) return;
    const double cu = u < 0.5 ? 0.25 : 0.75, cv = v < 0.5 ? 0.25 : 0.75;
    if (std::abs(u - cu) > 0.1 || std::abs(v - cv) > 0.1) return;  // near a cell centre only
    const bool opaque = (cu < 0.5) == (cv < 0.5);  // texels (0,0) and (1,1) have alpha 255
    if (opaque) {
      EXPECT_EQ(value.r, 0.0f) << "lit under an opaque cell at " << p.x << ", " << p.z;
      ++shadowed;
    } else {
      EXPECT_NEAR(value.r, full, 1e-4 * full) << "shadow under a cut-out at " << p.x << ", " << p.z;
      ++lit;
    }
  });
  EXPECT_GT(lit, 20);
  EXPECT_GT(shadowed, 20);
  // Under the middle of an opaque cell (u, v < 1/2: x, z < 0) and of a cut-out one.
  expectTexelAt(scene, baked, {-1.0f, 0.0f, -1.0f}, kUp, glm::vec3(0.0f), 0.0f);
  expectTexelAt(scene, baked, {1.0f, 0.0f, -1.0f}, kUp, glm::vec3(static_cast<float>(full)),
                static_cast<float>(1e-4 * full));
}

// A large 2 m x 2 m emitter 1 m above the floor, facing down with radiance L: below it, E/pi =
// L x (the view factor to the rectangle), from the classic corner formula summed over the four
// rectangles the point splits it into.
TEST(Bake, LargeAreaLightMatchesItsViewFactor) {
  GltfBuilder b = floorScene();
  const double radiance = 3.0;
  const int glow = b.addMaterial(
      {{"emissiveFactor", {1.0, 1.0, 1.0}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", radiance}}}}}});
  b.json()["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  MeshData panel;
  panel.positions = {{-1, 1, -1}, {1, 1, -1}, {1, 1, 1}, {-1, 1, 1}};
  panel.normals = {{0, -1, 0}, {0, -1, 0}, {0, -1, 0}, {0, -1, 0}};
  panel.indices = {0, 1, 2, 0, 2, 3};  // counter-clockwise seen from below
  panel.material = glow;
  b.addNode({{"mesh", b.addMesh({panel})}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;
  options.bounces = 0;
  options.samples = 256;
  const Baked baked = bakeScene(scene, 8.0f, options);
  // View factor from a point under a corner of a parallel w x l rectangle at height 1.
  auto corner = [](double w, double l) {
    const double sw = std::sqrt(1 + w * w), sl = std::sqrt(1 + l * l);
    return (w / sw * std::atan(l / sw) + l / sl * std::atan(w / sl)) / (2 * kPi);
  };
  double error = 0.0, sum = 0.0;
  int n = 0;
  forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    if (std::abs(p.x) > 0.9f || std::abs(p.z) > 0.9f) return;
    const double f = corner(1 - p.x, 1 - p.z) + corner(1 + p.x, 1 - p.z) +
                     corner(1 - p.x, 1 + p.z) + corner(1 + p.x, 1 + p.z);
    error += value.r - radiance * f;
    sum += radiance * f;
    ++n;
    // Per texel, 256 samples leave about 3.5% of noise (measured RMS); 15% is over 4 sigma for
    // each of the ~200 texels.
    EXPECT_NEAR(value.r, radiance * f, 0.15 * radiance * f) << "at " << p.x << ", " << p.z;
  });
  ASSERT_GT(n, 150);
  EXPECT_NEAR(error / sum, 0.0, 0.01);  // no bias on average
}

// Furnace: inside a closed box whose walls all emit radiance L and reflect albedo rho, the
// radiance is the same everywhere (each point sees walls alone), so it solves L' = L + rho L':
// L' = L / (1 - rho), which every texel reads as E/pi. B bounces keep the series' first terms,
// L(1 + rho + ... + rho^B).
Scene furnaceBox(double rho, double radiance) {
  GltfBuilder b;
  MeshData box = makeCube(1.0f);
  // Facing inwards: reverse every triangle and the normals.
  for (std::size_t i = 0; i < box.indices.size(); i += 3)
    std::swap(box.indices[i + 1], box.indices[i + 2]);
  for (glm::vec3& n : box.normals) n = -n;
  box.material = b.addMaterial(
      {{"pbrMetallicRoughness",
        {{"baseColorFactor", {rho, rho, rho, 1.0}}, {"metallicFactor", 0.0}}},
       {"emissiveFactor", {1.0, 1.0, 1.0}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", radiance}}}}}});
  b.json()["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  b.addNode({{"mesh", b.addMesh({box})}});
  return loadBuilt(b);
}

// The furnace box's mean E/pi over its texels: all of it and its sampled part, with the bake.
struct FurnaceMean {
  double all = 0.0, sampled = 0.0;
  Baked baked;
};

FurnaceMean bakeFurnace(const Scene& scene, const BakeOptions& options,
                        float texelsPerUnit = 8.0f) {
  FurnaceMean mean;
  mean.baked = bakeScene(scene, texelsPerUnit, options);
  double sum = 0.0, sampled = 0.0, backfaces = 0.0;
  int n = 0;
  for (const LightmapPage& page : mean.baked.result.pages)
    for (std::size_t i = 0; i < page.covered.size(); ++i)
      if (page.covered[i]) {
        sum += page.irradianceOverPi[i].g;
        sampled += page.sampledOverPi[i].g;
        backfaces += page.backfaceFraction[i];
        ++n;
      }
  EXPECT_GT(n, 300);
  // Inside the box every ray sees a wall's front.
  EXPECT_EQ(backfaces, 0.0);
  EXPECT_EQ(mean.baked.result.stats.bounces, options.bounces);
  EXPECT_EQ(mean.baked.result.stats.bounceCap,
            options.bounces == kUnboundedBounces ? kBounceCap : options.bounces);
  mean.all = sum / std::max(n, 1);
  mean.sampled = sampled / std::max(n, 1);
  return mean;
}

// Mean closest-hit rays a path of the bake traced.
double raysPerPath(const BakeResult& r) {
  return static_cast<double>(r.stats.pathRays) /
         (static_cast<double>(r.stats.texels) * r.stats.samples);
}

// --bounces N is exactly N bounces: the series' first N + 1 terms, and every path that the
// roulette does not end traces N + 1 rays.
TEST(Bake, FurnaceBoxGivesTheTruncatedSeries) {
  const double radiance = 2.0;
  for (const double rho : {0.5, 0.8}) {
    const Scene scene = furnaceBox(rho, radiance);
    for (const int bounces : {0, 1, 3, 8}) {
      BakeOptions options;
      options.bounces = bounces;
      options.samples = 64;
      double expected = 0.0;
      for (int k = 0; k <= bounces; ++k) expected += radiance * std::pow(rho, k);
      // Roulette's noise grows with the bounces: 4 times the texels for 8 (0.2% then, one
      // standard deviation, at rho = 0.8).
      const FurnaceMean mean = bakeFurnace(scene, options, bounces > 3 ? 16.0f : 8.0f);
      EXPECT_NEAR(mean.all, expected, 0.005 * expected) << rho << ", " << bounces << " bounces";
      // Emitters and bounces are all sampled (nothing here is exact).
      EXPECT_NEAR(mean.sampled, expected, 0.005 * expected) << rho << ", " << bounces;
      EXPECT_LE(raysPerPath(mean.baked.result), bounces + 1.0) << rho << ", " << bounces;
      if (bounces <= 2) {  // roulette starts at the third ray: none ends earlier in a closed box
        EXPECT_EQ(raysPerPath(mean.baked.result), bounces + 1.0) << rho << ", " << bounces;
      }
      EXPECT_TRUE(mean.baked.result.warnings.empty());
    }
  }
}

// The furnace box again, modelled facing out with a double-sided material (the way scenes are
// often published): DoubleSided::Auto bakes each wall for the side inside the box and gets the
// same series; Front bakes the outside, which sees nothing.
TEST(Bake, DoubleSidedBoxFacingOutIsBakedFromInside) {
  GltfBuilder b;
  MeshData box = makeCube(1.0f);
  const double rho = 0.5, radiance = 2.0;
  box.material = b.addMaterial(
      {{"pbrMetallicRoughness",
        {{"baseColorFactor", {rho, rho, rho, 1.0}}, {"metallicFactor", 0.0}}},
       {"doubleSided", true},
       {"emissiveFactor", {1.0, 1.0, 1.0}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", radiance}}}}}});
  b.json()["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  b.addNode({{"mesh", b.addMesh({box})}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;
  options.bounces = 3;
  options.samples = 64;
  double expected = 0.0;
  for (int k = 0; k <= options.bounces; ++k) expected += radiance * std::pow(rho, k);
  auto mean = [](const Baked& baked) {
    double sum = 0.0;
    int n = 0;
    for (const LightmapPage& page : baked.result.pages)
      for (std::size_t i = 0; i < page.covered.size(); ++i)
        if (page.covered[i]) sum += page.irradianceOverPi[i].g, ++n;
    return n ? sum / n : 0.0;
  };
  const Baked automatic = bakeScene(scene, 8.0f, options);
  EXPECT_EQ(automatic.result.stats.doubleSidedCharts, automatic.atlas.charts.charts.size());
  EXPECT_EQ(automatic.result.stats.backCharts, automatic.result.stats.doubleSidedCharts);
  EXPECT_NEAR(mean(automatic), expected, 0.01 * expected);
  options.doubleSided = DoubleSided::Front;
  const Baked front = bakeScene(scene, 8.0f, options);
  EXPECT_EQ(front.result.stats.backCharts, 0u);
  EXPECT_LT(mean(front), 1e-6);
}

// A double-sided floor in the open under a point light: its back sees no more of the scene than
// its front (nothing at all), so Auto keeps the front, and the light of a plain floor.
TEST(Bake, DoubleSidedPlaneInTheOpenKeepsItsFront) {
  GltfBuilder b = floorScene();
  b.json()["meshes"][0]["primitives"][0]["material"] = b.addMaterial({{"doubleSided", true}});
  addLight(b, {{"type", "point"}, {"intensity", 100.0}}, {{"translation", {0.0, 1.0, 0.0}}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;
  options.samples = 4;
  const Baked baked = bakeScene(scene, 2.0f, options);
  EXPECT_GT(baked.result.stats.doubleSidedCharts, 0u);
  EXPECT_EQ(baked.result.stats.backCharts, 0u);
}

// --double-sided both: a double-sided floor between a 100 cd light 1 m above it and another
// 2 m below. Each side gets its own instance, charts and light map, baked for the side it faces:
// direct irradiance I d / r^3 from its own light, none from the other.
TEST(Bake, DoubleSidedBothBakesEachSideWithItsOwnLight) {
  GltfBuilder b = floorScene();
  b.json()["meshes"][0]["primitives"][0]["material"] = b.addMaterial({{"doubleSided", true}});
  addLight(b, {{"type", "point"}, {"intensity", 100.0}}, {{"translation", {0.0, 1.0, 0.0}}});
  addLight(b, {{"type", "point"}, {"intensity", 100.0}}, {{"translation", {0.0, -2.0, 0.0}}});
  Scene scene = loadBuilt(b);
  ASSERT_EQ(splitDoubleSided(scene), 1u);
  ASSERT_EQ(scene.instances.size(), 2u);
  EXPECT_EQ(scene.instances[1].backOf, 0);
  EXPECT_EQ(scene.instances[0].back, 1);
  EXPECT_FALSE(
      scene.materials[scene.triangleMaterial[scene.instances[1].firstTriangle]].doubleSided);
  BakeOptions options = directOnly();
  options.doubleSided = DoubleSided::Both;
  options.samples = 16;
  const Baked baked = bakeScene(scene, 4.0f, options);
  EXPECT_EQ(baked.result.stats.backCharts, 0u);
  double ratio[2] = {0, 0};
  int count[2] = {0, 0};
  for (std::size_t p = 0; p < baked.samples.size(); ++p)
    for (std::size_t i = 0; i < baked.samples[p].triangle.size(); ++i) {
      const std::int32_t t = baked.samples[p].triangle[i];
      if (t < 0) continue;
      const glm::vec3 at = baked.samples[p].position[i];
      if (glm::length(glm::vec2(at.x, at.z)) > 2.0f) continue;
      const int side = scene.triangleInstance[static_cast<std::size_t>(t)] == 1 ? 1 : 0;
      const double d = side == 0 ? 1.0 : 2.0;
      const double r = glm::length(glm::dvec3(at) - glm::dvec3(0.0, side == 0 ? 1.0 : -2.0, 0.0));
      const double expected = 100.0 * d / (r * r * r) / kPi;
      ratio[side] += baked.result.pages[p].irradianceOverPi[i].g / expected;
      ++count[side];
    }
  for (int side = 0; side < 2; ++side) {
    ASSERT_GT(count[side], 20) << side;
    EXPECT_NEAR(ratio[side] / count[side], 1.0, 0.03) << (side ? "back" : "front");
  }
}

// By default paths go on until Russian roulette ends them: the bake reads the whole series,
// L / (1 - rho), not the 3 bounces' L(1 + rho + rho^2 + rho^3) (6% less at rho = 0.5, 41% at 0.8,
// 81% at 0.95). The cap of 128 bounces cuts rho^129 of it: 0.13% at 0.95. Roulette's noise: a
// path's bounce count is geometric, its standard deviation sqrt(rho) / (1 - rho) bounces (19 at
// 0.95), so the ~1,500 texels' 256 paths give the mean to 0.13% (one standard deviation) at
// 0.95, better below: 0.5% holds every bias and noise with room.
TEST(Bake, FurnaceBoxConvergesByDefault) {
  const double radiance = 2.0;
  for (const double rho : {0.5, 0.8, 0.95}) {
    const Scene scene = furnaceBox(rho, radiance);
    BakeOptions options;
    ASSERT_EQ(options.bounces, kUnboundedBounces);
    options.samples = 256;
    const double converged = radiance / (1.0 - rho);
    const FurnaceMean mean = bakeFurnace(scene, options, 16.0f);
    EXPECT_NEAR(mean.all, converged, 0.005 * converged) << "albedo " << rho;
    // Three rays each, then roulette: kept with the throughput's rho^3, then rho a bounce, so
    // 3 + rho^3 / (1 - rho) rays on average (3.25, 5.56, 20.1).
    const double rays = 3.0 + rho * rho * rho / (1.0 - rho);
    EXPECT_NEAR(raysPerPath(mean.baked.result), rays, 0.02 * rays) << "albedo " << rho;
    // The cost is said only where paths run long.
    EXPECT_EQ(mean.baked.result.warnings.size(), rho < 0.9 ? 0u : 1u) << "albedo " << rho;
  }
}

// Long paths keep the bytes the same for any thread count.
TEST(Bake, FurnaceBoxSameBytesForAnyThreadCount) {
  const Scene scene = furnaceBox(0.9, 1.0);
  BakeOptions options;
  options.samples = 8;
  expectSameBytesForOneAndTwoThreads(scene, options);
}

// Where roulette cannot end a path (albedo 1 all round: its throughput stays 1, kept with
// probability 1), the cap does: every path makes kBounceCap bounces and the texels read
// L(1 + kBounceCap), finite where the physics diverges; the warning names the white material.
TEST(Bake, FurnaceBoxOfAlbedoOneStopsAtTheCapAndSaysWhy) {
  const double radiance = 1.0;
  const Scene scene = furnaceBox(1.0, radiance);
  BakeOptions options;
  options.samples = 8;
  const FurnaceMean mean = bakeFurnace(scene, options);
  const double capped = radiance * (1 + kBounceCap);
  EXPECT_NEAR(mean.all, capped, 0.005 * capped);
  EXPECT_EQ(raysPerPath(mean.baked.result), kBounceCap + 1.0);
  ASSERT_EQ(mean.baked.result.warnings.size(), 1u);
  const std::string& w = mean.baked.result.warnings[0];
  EXPECT_NE(w.find("129.0 rays"), std::string::npos) << w;
  EXPECT_NE(w.find("100% of the surface area has albedo 0.95 or more"), std::string::npos) << w;
  EXPECT_NE(w.find("BakeOptions::bounces"), std::string::npos) << w;
  // --bounces 3 caps it: L(1 + 3), no warning.
  options.bounces = 3;
  const FurnaceMean three = bakeFurnace(scene, options);
  EXPECT_NEAR(three.all, 4.0 * radiance, 0.005 * 4.0 * radiance);
  EXPECT_TRUE(three.baked.result.warnings.empty());
}

// Under a constant sky L an open upward plane reads L; beside a long wall of height H at
// distance d the wall hides (1 - d / sqrt(d^2 + H^2)) / 2 of the cosine-weighted sky.
TEST(Bake, SkyAndAWallThatHidesPartOfIt) {
  const Scene scene = loadBuilt(floorAndWall());
  BakeOptions options;
  options.bounces = 0;
  options.samples = 64;
  options.skyRadiance = glm::vec3(1.5f);
  const Baked baked = bakeScene(scene, 4.0f, options);
  // Average texels in bands of distance from the wall, near the middle of its length.
  std::map<int, std::pair<double, int>> bands;
  forEachTexelOn(baked, kFloor, [&](const glm::vec3& p, const glm::vec3& value) {
    if (std::abs(p.x) > 4.0f) return;
    const int band = static_cast<int>(std::floor((p.z + 10.0f) / 2.0f));  // 2 m bands
    bands[band].first += value.r;
    ++bands[band].second;
  });
  ASSERT_GE(bands.size(), 8u);
  for (const auto& [band, acc] : bands) {
    const double expected = 1.5 * skyViewOfBand(band);
    EXPECT_NEAR(acc.first / acc.second, expected, 0.02 * expected) << "band " << band;
  }
}

}  // namespace
}  // namespace lightbake::test

namespace lightbake::test {
namespace {

// Ambient occlusion beside the same 2 m wall: with a reach beyond the wall it is the sky-view
// formula; with a reach shorter than the distance to the wall nothing blocks it.
TEST(Bake, AmbientOcclusionSeesTheWallOnlyWithinReach) {
  const Scene scene = loadBuilt(floorAndWall(), "ao");
  for (float reach : {1000.0f, 1.0f}) {
    BakeOptions options;
    options.bounces = 0;
    options.samples = 256;
    options.aoDistance = reach;
    const Baked baked = bakeScene(scene, 4.0f, options);
    std::map<int, std::pair<double, int>> bands;
    forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
      if (std::abs(t.position.x) > 4.0f) return;
      const int band = static_cast<int>(std::floor((t.position.z + 10.0f) / 2.0f));
      bands[band].first += t.lightmap->ambientOcclusion[t.index];
      ++bands[band].second;
    });
    ASSERT_GE(bands.size(), 8u);
    for (const auto& [band, acc] : bands) {
      // Beyond the reach the wall cannot occlude (band 0 has texels within 1 m of it, so it is
      // left out for the short reach).
      if (reach < 100 && band == 0) continue;
      const double expected = reach > 100 ? skyViewOfBand(band) : 1.0;
      EXPECT_NEAR(acc.first / acc.second, expected, 0.02) << "reach " << reach << " band " << band;
    }
  }
}

// A Radiance .hdr of the given pixels (rows top first), RGBE written by hand so the test does
// not lean on the encoder it could be checking.
void writeHdr(const std::filesystem::path& path, int width, int height,
              const std::vector<float>& grey) {
  std::string hdr = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y " + std::to_string(height) + " +X " +
                    std::to_string(width) + "\n";
  for (float v : grey) {
    int e;
    const float m = std::frexp(v, &e);  // v = m 2^e, m in [0.5, 1)
    const auto c = static_cast<char>(static_cast<unsigned char>(m * 256.0f));
    hdr += v > 0 ? std::string{c, c, c, static_cast<char>(e + 128)} : std::string(4, '\0');
  }
  writeText(path, hdr);
}

// An equirectangular sky whose upper half is 2 and lower half 7: an upward plane sees only the
// upper half, so every texel reads 2.
TEST(Bake, SkyImageUpperHalfLightsAnUpwardPlane) {
  const auto dir = tempDir("BakeSkyImage");
  writeHdr(dir / "sky.hdr", 4, 2, {2, 2, 2, 2, 7, 7, 7, 7});
  const EnvironmentMap sky = loadEnvironmentMap(dir / "sky.hdr");
  ASSERT_EQ(sky.width, 4);
  ASSERT_EQ(sky.height, 2);
  EXPECT_EQ(sky.lookup(glm::vec3(0, 1, 0)), glm::vec3(2.0f));
  EXPECT_EQ(sky.lookup(glm::vec3(0, -1, 0)), glm::vec3(7.0f));
  const Scene scene = loadBuilt(floorScene());
  BakeOptions options = directOnly();
  options.samples = 256;
  options.skyMap = &sky;
  const Baked baked = bakeScene(scene, 2.0f, options);
  // Sky samples that land in the lower half are wasted, so a texel is unbiased but not exact.
  double sum = 0.0;
  const int n = forEachTexelOn(baked, kFloor, [&](const glm::vec3&, const glm::vec3& value) {
    EXPECT_NEAR(value.r, 2.0f, 0.6f);
    sum += value.r;
  });
  EXPECT_GT(n, 1000);
  EXPECT_NEAR(sum / n, 2.0, 0.005);
  expectTexelAt(scene, baked, {3.0f, 0.0f, 3.0f}, kUp, glm::vec3(2.0f), 0.6f);
  writeText(dir / "broken.hdr", "#?RADIANCE\nnot really\n");
  EXPECT_THROW(loadEnvironmentMap(dir / "broken.hdr"), Error);
  std::filesystem::remove_all(dir);
}

// A dim sky with a one-pixel sun 25 000 times brighter: importance sampling finds the sun at
// every texel, so 64 samples give every texel the analytic E/pi within 12% (the misses are
// sun samples lost below the horizon). Cosine sampling alone would hit the sun with about
// one ray in 300, and most texels would read a tenth of the answer.
TEST(Bake, SkyImageWithASmallSunIsImportanceSampled) {
  const auto dir = tempDir("BakeSkySun");
  const int w = 64, h = 32, sunX = 40, sunY = 9;
  std::vector<float> grey(w * h, 0.2f);
  grey[sunY * w + sunX] = 5000.0f;
  writeHdr(dir / "sky.hdr", w, h, grey);
  const EnvironmentMap sky = loadEnvironmentMap(dir / "sky.hdr");
  // E/pi on an upward plane: (1/pi) sum of L cos(theta) over the upper rows, each pixel's
  // integral of cos(theta) d(omega) being dphi (sin^2 theta1 - sin^2 theta0) / 2.
  const double pi = 3.14159265358979;
  double expected = 0.0;
  for (int y = 0; y < h / 2; ++y) {
    const double s0 = std::sin(y * pi / h), s1 = std::sin((y + 1) * pi / h);
    for (int x = 0; x < w; ++x)
      expected += sky.radiance[y * w + x].r * (2.0 * pi / w) * (s1 * s1 - s0 * s0) / 2.0;
  }
  expected /= pi;
  const Scene scene = loadBuilt(floorScene());
  BakeOptions options = directOnly();
  options.samples = 64;
  options.skyMap = &sky;
  const Baked baked = bakeScene(scene, 2.0f, options);
  double sum = 0.0;
  const int n = forEachTexelOn(baked, kFloor, [&](const glm::vec3&, const glm::vec3& value) {
    EXPECT_NEAR(value.r, expected, 0.12 * expected);
    sum += value.r;
  });
  EXPECT_GT(n, 1000);
  EXPECT_NEAR(sum / n, expected, 0.005 * expected);
  expectTexelAt(scene, baked, {3.0f, 0.0f, -3.0f}, kUp, glm::vec3(static_cast<float>(expected)),
                static_cast<float>(0.12 * expected));
  std::filesystem::remove_all(dir);
}

// The EXR written for a page reads back as the same values (to half precision).
TEST(Bake, ExrRoundTripsTheValues) {
  const int w = 5, h = 3;
  std::vector<glm::vec3> values;
  for (int i = 0; i < w * h; ++i) values.emplace_back(0.1f * i, 2.0f + i, 1000.0f / (i + 1));
  const std::vector<std::uint8_t> bytes = encodeExrHalf(w, h, values);
  const auto dir = tempDir("BakeExr");
  writeBytes(dir / "page.exr", bytes);
  Imf::RgbaInputFile file((dir / "page.exr").c_str());
  const Imath::Box2i window = file.dataWindow();
  ASSERT_EQ(window.max.x - window.min.x + 1, w);
  ASSERT_EQ(window.max.y - window.min.y + 1, h);
  std::vector<Imf::Rgba> pixels(static_cast<std::size_t>(w) * h);
  file.setFrameBuffer(pixels.data(), 1, w);
  file.readPixels(window.min.y, window.max.y);
  for (int i = 0; i < w * h; ++i) {
    EXPECT_NEAR(pixels[i].r, values[i].r, 1e-3 * values[i].r + 1e-4);
    EXPECT_NEAR(pixels[i].g, values[i].g, 1e-3 * values[i].g);
    EXPECT_NEAR(pixels[i].b, values[i].b, 1e-3 * values[i].b);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lightbake::test

namespace lightbake::test {
namespace {

// Supersampling (BakeOptions::supersample).

// Direct light only, N x N sub-samples and one path per sub-sample.
BakeOptions supersampled(int n) {
  BakeOptions o = directOnly();
  o.supersample = n;
  o.samples = n * n;
  return o;
}

// The affine map from page texel coordinates to world space on triangle t's plane.
struct TexelToWorld {
  glm::dvec3 origin, perU, perV;  // world at texel (0, 0), and its change per texel in u and v
  TexelToWorld(const Scene& scene, const Atlas& atlas, std::uint32_t t) {
    const PageSize page = atlas.pages[static_cast<std::size_t>(atlas.uvs.trianglePage[t])];
    const glm::dvec2 size(page.width, page.height);
    glm::dvec2 q[3];
    for (int k = 0; k < 3; ++k) q[k] = glm::dvec2(atlas.uvs.cornerUVs[3 * t + k]) * size;
    const glm::dvec3 p0 = corner(scene, t, 0), e1 = corner(scene, t, 1) - p0,
                     e2 = corner(scene, t, 2) - p0;
    const glm::dvec2 d1 = q[1] - q[0], d2 = q[2] - q[0];
    const double det = d1.x * d2.y - d2.x * d1.y;
    perU = (e1 * d2.y - e2 * d1.y) / det;
    perV = (e2 * d1.x - e1 * d2.x) / det;
    origin = p0 - q[0].x * perU - q[0].y * perV;
  }
  glm::dvec3 operator()(double u, double v) const { return origin + u * perU + v * perV; }
};

// A sun straight down over the floor, and a double-sided sheet at y = 1 over the half-plane
// x + 0.37 z < 0.3: its shadow edge crosses the floor's texels at a slant, cutting them
// anywhere. Without supersampling a texel is black or fully lit by where its centre falls;
// with 4 x 4 sub-samples it reads the lit share of its square to within the 1/16 the
// sub-samples resolve (an edge along the texel grid could be half a column, 1/8, off; one at
// this slant stays within 1/16).
TEST(Bake, SupersamplingAntiAliasesAShadowEdge) {
  GltfBuilder b = floorScene();
  const int twoSided = b.addMaterial({{"doubleSided", true}});
  auto lit = [](double x, double z) { return x + 0.37 * z > 0.3; };
  MeshData sheet;
  sheet.positions = {{0.3f + 0.37f * 30.0f, 1, -30}, {0.3f - 0.37f * 30.0f, 1, 30}, {-60, 1, 0}};
  sheet.normals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
  sheet.indices = {0, 1, 2};
  sheet.material = twoSided;
  b.addNode({{"mesh", b.addMesh({sheet})}});
  addLight(b, {{"type", "directional"}, {"intensity", 1000.0}}, {{"rotation", kPointDown}});
  const Scene scene = loadBuilt(b);
  const double full = 1000.0 / kPi;
  std::map<int, double> meanError;
  for (int n : {1, 4}) {
    const Baked baked = bakeScene(scene, 4.0f, supersampled(n));
    int cut = 0, between = 0;
    double errorSum = 0.0, worst = 0.0;
    forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
      if (std::max(std::abs(t.position.x), std::abs(t.position.z)) > 9.0f) return;
      // The lit share of the texel's square, on a 64 x 64 grid (exact to well under 1/64
      // for a straight edge).
      const TexelToWorld world(scene, baked.atlas, static_cast<std::uint32_t>(t.triangle));
      const double x = t.x, y = t.y;
      int litCells = 0;
      for (int a = 0; a < 64; ++a)
        for (int k = 0; k < 64; ++k) {
          const glm::dvec3 w = world(x + (k + 0.5) / 64.0, y + (a + 0.5) / 64.0);
          litCells += lit(w.x, w.z) ? 1 : 0;
        }
      const double share = litCells / 4096.0;
      const double value = t.value.r / full;
      if (share <= 0.0 || share >= 1.0) {
        EXPECT_NEAR(value, share, 1e-4) << "texel " << x << ", " << y << " the edge misses";
        return;
      }
      ++cut;
      if (value > 1e-4 && value < 1.0 - 1e-4) ++between;
      if (n == 1) {
        EXPECT_TRUE(value < 1e-4 || value > 1.0 - 1e-4) << "texel " << x << ", " << y;
      } else {
        EXPECT_NEAR(value, share, 1.0 / 16.0) << "texel " << x << ", " << y;
      }
      errorSum += std::abs(value - share);
      worst = std::max(worst, std::abs(value - share));
    });
    ASSERT_GT(cut, 60);
    meanError[n] = errorSum / cut;
    std::printf(
        "supersample %d: %d texels cut by the edge, %d between dark and lit, "
        "|value - lit share| mean %.4f, worst %.4f\n",
        n, cut, between, meanError[n], worst);
    if (n == 1) {
      EXPECT_EQ(between, 0);
    } else {
      EXPECT_GT(between, cut * 3 / 4);
      EXPECT_LT(meanError[n], 1.0 / 32.0);
    }
  }
  EXPECT_LT(meanError[4], 0.25 * meanError[1]);
}

// Under a point light a supersampled texel reads the analytic E/pi averaged over its
// sub-samples, which on a smooth field is the centre's value to well under a percent; the
// sub-samples spread evenly round the centre.
TEST(Bake, SupersampledPointLightIsTheAverageOverTheTexel) {
  GltfBuilder b = floorScene();
  const double intensity = 100.0, h = 2.0;
  addLight(b, {{"type", "point"}, {"intensity", intensity}}, {{"translation", {1.0, h, -2.0}}});
  const Scene scene = loadBuilt(b);
  const glm::dvec3 light(1.0, h, -2.0);
  auto analytic = [&](const glm::vec3& p) {
    const glm::dvec3 d = light - glm::dvec3(p);
    const double r = glm::length(d);
    return intensity * (d.y / r) / (kPi * r * r);
  };
  for (int n : {2, 3}) {
    const Baked baked = bakeScene(scene, 4.0f, supersampled(n));
    for (const TexelSamples& s : baked.result.samples) {
      ASSERT_EQ(s.supersample, n);
      ASSERT_EQ(s.subPosition.size(), s.triangle.size() * n * n);
    }
    int checked = 0;
    forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
      // The texel's centre and sub-samples as baked.
      const glm::vec3 c = t.baked->position[t.index];
      if (std::max(std::abs(c.x), std::abs(c.z)) > 9.5f) return;
      double expected = 0.0;
      glm::dvec3 mean(0.0);
      for (int k = 0; k < n * n; ++k) {
        expected += analytic(t.baked->subPosition[t.index * n * n + k]) / (n * n);
        mean += glm::dvec3(t.baked->subPosition[t.index * n * n + k]) / static_cast<double>(n * n);
      }
      EXPECT_NEAR(t.value.r, expected, 1e-4 * expected) << "at " << c.x << ", " << c.z;
      EXPECT_NEAR(t.value.r, analytic(c), 0.01 * analytic(c)) << "at " << c.x << ", " << c.z;
      EXPECT_NEAR(glm::length(mean - glm::dvec3(c)), 0.0, 1e-4);
      ++checked;
    });
    EXPECT_GT(checked, 5000);
  }
}

// Bounces, AO and several passes with supersampling: the same bytes for 1 and 2 threads and
// for any pass size; passes are whole rounds of sub-samples.
TEST(Bake, SupersampledSameBytesForAnyThreadCountAndPassSize) {
  GltfBuilder b = floorScene();
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 2.0f, 0.0f))})}});
  addLight(b, {{"type", "point"}, {"intensity", 80.0}}, {{"translation", {2.0, 5.0, 1.0}}});
  const Scene scene = loadBuilt(b);
  BakeOptions options;
  options.samples = 8;
  options.supersample = 2;
  options.aoDistance = 2.0f;
  options.skyRadiance = glm::vec3(0.2f);
  std::vector<Baked> runs;
  std::vector<int> reported;
  for (auto [threads, pass] : {std::pair{1, 0}, std::pair{2, 0}, std::pair{2, 3}}) {
    options.threads = threads;
    options.samplesPerPass = pass;
    reported.clear();
    options.progress = [&](const BakeProgress& p) { reported.push_back(p.samplesDone); };
    runs.push_back(bakeScene(scene, 8.0f, options));
  }
  // Passes of 3 become whole rounds of the 4 sub-samples.
  EXPECT_EQ(reported, (std::vector<int>{4, 8}));
  auto same = [](const auto& a, const auto& c) {
    return a.size() == c.size() && std::memcmp(a.data(), c.data(), a.size() * sizeof(a[0])) == 0;
  };
  for (std::size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[0].result.pages.size(), runs[r].result.pages.size());
    for (std::size_t p = 0; p < runs[0].result.pages.size(); ++p) {
      const LightmapPage &a = runs[0].result.pages[p], &c = runs[r].result.pages[p];
      EXPECT_TRUE(same(a.irradianceOverPi, c.irradianceOverPi)) << "run " << r;
      EXPECT_TRUE(same(a.sampledOverPi, c.sampledOverPi)) << "run " << r;
      EXPECT_TRUE(same(a.ambientOcclusion, c.ambientOcclusion)) << "run " << r;
      EXPECT_TRUE(same(a.backfaceFraction, c.backfaceFraction)) << "run " << r;
      EXPECT_TRUE(
          same(runs[0].result.samples[p].subPosition, runs[r].result.samples[p].subPosition));
    }
  }
  EXPECT_EQ(runs[0].result.stats.supersample, 2);
}

// Texels at chart borders: sub-points beyond every triangle of the chart are clamped onto the
// nearest one, so every sub-sample of every covered texel lies on a triangle of the texel's own
// chart, with finite unit normals, less than a texel from their sub-point. On the floor some
// land on its outer edge (|x| or |z| = 10).
TEST(Bake, SupersampledTexelsAtChartBordersStayOnTheSurface) {
  GltfBuilder b = floorScene();
  b.addNode({{"mesh", b.addMesh({makeCube(0.7f, glm::vec3(0.3f, 2.0f, -0.2f))})}});
  b.addNode({{"mesh", b.addMesh({uvSphere(0.8, 12, 8)})}, {"translation", {4.0, 1.0, 3.0}}});
  const Scene scene = loadBuilt(b);
  const Atlas atlas = packAt(scene, 3.37f);  // the floor's far borders fall 0.4 texels into texels
  const int n = 3;
  const std::vector<TexelSamples> pages = rasterizeTexels(scene, atlas, n);
  int onFloorEdge = 0, clamped = 0, subSamples = 0;
  for (const TexelSamples& s : pages)
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) {
        for (int k = 0; k < n * n; ++k) EXPECT_EQ(s.subTriangle[i * n * n + k], -1);
        continue;
      }
      const int chart = atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
      for (int k = 0; k < n * n; ++k) {
        const std::size_t j = i * n * n + k;
        ASSERT_GE(s.subTriangle[j], 0);
        const auto t = static_cast<std::uint32_t>(s.subTriangle[j]);
        EXPECT_EQ(atlas.charts.chartOfTriangle[t], chart);
        const glm::vec3 x = s.subPosition[j];
        ASSERT_TRUE(std::isfinite(x.x) && std::isfinite(x.y) && std::isfinite(x.z));
        EXPECT_NEAR(glm::length(s.subNormal[j]), 1.0f, 1e-4f);
        EXPECT_NEAR(glm::length(s.subGeometricNormal[j]), 1.0f, 1e-4f);
        // On triangle t: in its plane, with barycentric coordinates in [0, 1].
        const glm::dvec3 a = corner(scene, t, 0), e1 = corner(scene, t, 1) - a,
                         e2 = corner(scene, t, 2) - a, d = glm::dvec3(x) - a;
        const glm::dvec3 normal = glm::normalize(glm::cross(e1, e2));
        EXPECT_NEAR(glm::dot(d, normal), 0.0, 1e-5);
        const double d11 = glm::dot(e1, e1), d12 = glm::dot(e1, e2), d22 = glm::dot(e2, e2);
        const double q1 = glm::dot(d, e1), q2 = glm::dot(d, e2), det = d11 * d22 - d12 * d12;
        const double v = (d22 * q1 - d12 * q2) / det, w = (d11 * q2 - d12 * q1) / det;
        EXPECT_GE(v, -1e-4);
        EXPECT_GE(w, -1e-4);
        EXPECT_LE(v + w, 1.0 + 1e-4);
        // Clamped: the sub-point (texel space) is not where the sample lies on the triangle.
        glm::dvec2 q[3];
        atlasTexels(atlas, t, q);
        const glm::dvec2 onTriangle = (1.0 - v - w) * q[0] + v * q[1] + w * q[2];
        const glm::dvec2 subPoint(static_cast<double>(i % s.width) + (k % n + 0.5) / n,
                                  static_cast<double>(i / s.width) + (k / n + 0.5) / n);
        const double off = glm::length(onTriangle - subPoint);
        EXPECT_LT(off, std::sqrt(2.0)) << "a sub-sample clamped beyond its texel";
        if (off > 1e-3) ++clamped;
        if (std::abs(x.y) < 1e-6f && std::max(std::abs(x.x), std::abs(x.z)) > 10.0f - 1e-4f)
          ++onFloorEdge;
        ++subSamples;
      }
    }
  EXPECT_GT(subSamples, 9 * 4000);
  EXPECT_GT(clamped, 500);
  EXPECT_GT(onFloorEdge, 100);
}

// Unocclude moves sub-samples as it moves centres: floor sub-samples just inside the footprint
// of a box standing on the floor (less than half a texel in) end up outside it.
TEST(Bake, UnoccludeMovesSubSamplesOutOfABox) {
  GltfBuilder b = floorScene();
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 1.0f, 0.0f))})}});
  addLight(b, {{"type", "point"}, {"intensity", 80.0}}, {{"translation", {2.0, 5.0, 1.0}}});
  const Scene scene = loadBuilt(b);
  const float texelsPerUnit = 8.0f;
  const Baked baked = bakeScene(scene, texelsPerUnit, supersampled(2));
  const std::vector<TexelSamples> raw = rasterizeTexels(scene, baked.atlas, 2);
  int inside = 0;
  for (std::size_t p = 0; p < raw.size(); ++p)
    for (std::size_t j = 0; j < raw[p].subTriangle.size(); ++j) {
      const glm::vec3 x = raw[p].subPosition[j];
      if (raw[p].subTriangle[j] < 0 || std::abs(x.y) > 1e-6f || raw[p].subNormal[j].y < 0.99f)
        continue;
      const double depth = 1.0 - std::max(std::abs(x.x), std::abs(x.z));  // inside the box
      if (depth <= 0.0 || depth > 0.5 / texelsPerUnit) continue;
      const glm::vec3 moved = baked.result.samples[p].subPosition[j];
      EXPECT_GT(std::max(std::abs(moved.x), std::abs(moved.z)), 1.0f)
          << "sub-sample at " << x.x << ", " << x.z << " left inside the box";
      ++inside;
    }
  EXPECT_GT(inside, 50);
  EXPECT_GT(baked.result.stats.unoccludedTexels, 0u);
}

}  // namespace
}  // namespace lightbake::test

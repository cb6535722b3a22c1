// Shadowmask (BakeOptions::shadowmask): a mixed light's direct light leaves the light map for a
// channel of the shadow-mask pages, its unoccluded fraction. The physics: mask x the light's
// analytic direct irradiance (I cos / r^2) is what the light map holds for the same light baked
// as static; 1 where open, 0 in the umbra, between in a sized light's penumbra; bounced light
// stays in the light map; a fifth mixed light bakes as static with a warning; without the
// option every byte is what it was.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <lightbake/bake.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/post.h>
#include <lightbake/render.h>

#include "bake_test_util.h"
#include "core/math.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kTexelsPerUnit = 8.0f;
const glm::vec3 kLight(0.6f, 4.0f, 0.3f);
constexpr double kCandela = 100.0;

// An 8 m x 8 m floor (y = 0, facing up, centred on the origin) under a 1 m cube whose bottom is
// at y = 1, and point lights given as (light json, node json).
Scene occluderScene(const std::vector<std::pair<nlohmann::json, nlohmann::json>>& lights) {
  GltfBuilder b;
  MeshData floor = gridPlane(4, 4, 2.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(4.0f, 0.0f, 4.0f);
  b.addNode({{"mesh", b.addMesh({floor})}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, glm::vec3(0.0f, 1.5f, 0.0f))})}});
  for (const auto& [light, node] : lights) addLight(b, light, node);
  return loadBuilt(b);
}

nlohmann::json pointLight(const std::string& name, const std::string& mode, double radius = 0.0) {
  nlohmann::json ours = {{"mode", mode}};
  if (radius > 0) ours["radius"] = radius;
  return {{"type", "point"},
          {"name", name},
          {"intensity", kCandela},
          {"extras", {{"lightbake", ours}}}};
}

nlohmann::json at(const glm::vec3& p) {
  return {{"translation", {p.x, p.y, p.z}}};
}

// Bakes `scene` on `atlas` with `options`, shadowmask on or off.
BakeResult bakeWith(const Scene& scene, const Atlas& atlas, BakeOptions options, bool shadowmask) {
  options.shadowmask = shadowmask;
  return bake(scene, atlas, options);
}

// E/pi of a point light of kCandela at `light` on the floor (normal +Y) at p, unshadowed.
double analyticOverPi(const glm::vec3& light, const glm::vec3& p) {
  const glm::dvec3 d = glm::dvec3(light) - glm::dvec3(p);
  const double r = glm::length(d);
  return kCandela * (d.y / r) / (r * r) / kPi;
}

// Calls check(page, index, position) for the covered floor texels of a bake (its samples as
// baked, so after unocclude).
template <typename Check>
int forFloorTexels(const BakeResult& r, Check check) {
  int count = 0;
  for (std::size_t p = 0; p < r.samples.size(); ++p) {
    const TexelSamples& s = r.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0 || s.geometricNormal[i].y < 0.99f || std::abs(s.position[i].y) > 1e-4f)
        continue;
      check(p, i, s.position[i]);
      ++count;
    }
  }
  return count;
}

// Where the segment from p to the light passes through the cube grown by `grow` metres.
bool blocked(const glm::vec3& p, const glm::vec3& light, double grow) {
  const glm::dvec3 lo(-0.5 - grow, 1.0 - grow, -0.5 - grow), hi(0.5 + grow, 2.0 + grow, 0.5 + grow);
  const glm::dvec3 o(p), d = glm::dvec3(light) - glm::dvec3(p);
  double tMin = 0.0, tMax = 1.0;
  for (int a = 0; a < 3; ++a) {
    double t0 = (lo[a] - o[a]) / d[a], t1 = (hi[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    tMin = std::max(tMin, t0);
    tMax = std::min(tMax, t1);
  }
  return tMin <= tMax;
}

// The plane test: a mixed point light over a floor with a cube between. Its mask x I cos / r^2
// is the light map of the same light baked static, texel by texel within 1%; the mask is 1 in
// the open and 0 in the umbra; the light map with the mask holds none of its direct light.
TEST(Shadowmask, MaskTimesAnalyticLightIsTheStaticLightMap) {
  const Scene scene = occluderScene({{pointLight("sun lamp", "mixed"), at(kLight)}});
  ASSERT_EQ(scene.lights.size(), 1u);
  ASSERT_EQ(scene.lights[0].mode, LightMode::Mixed);
  const Atlas atlas = packAt(scene, kTexelsPerUnit);
  const BakeResult baked = bakeWith(scene, atlas, directOnly(), false);
  const BakeResult masked = bakeWith(scene, atlas, directOnly(), true);
  ASSERT_TRUE(baked.shadowMaskLights.empty());
  ASSERT_EQ(masked.shadowMaskLights, std::vector<int>{0});
  ASSERT_EQ(masked.pages.size(), baked.pages.size());
  int lit = 0, umbra = 0;
  double worst = 0.0;
  const int n = forFloorTexels(masked, [&](std::size_t p, std::size_t i, const glm::vec3& x) {
    const float mask = masked.pages[p].shadowMask[i].x;
    const double expected = baked.pages[p].irradianceOverPi[i].r;
    const double product = mask * analyticOverPi(kLight, x);
    EXPECT_NEAR(product, expected, 0.01 * expected + 1e-7) << "at " << x.x << ", " << x.z;
    if (expected > 0) worst = std::max(worst, std::abs(product - expected) / expected);
    // No direct light of it in the light map; the unused channels stay 1.
    EXPECT_EQ(masked.pages[p].irradianceOverPi[i], glm::vec3(0.0f));
    EXPECT_EQ(masked.pages[p].shadowMask[i].y, 1.0f);
    EXPECT_EQ(masked.pages[p].shadowMask[i].w, 1.0f);
    const bool inside = blocked(x, kLight, -0.05), outside = !blocked(x, kLight, 0.05);
    if (inside) {
      EXPECT_EQ(mask, 0.0f) << "umbra at " << x.x << ", " << x.z;
      ++umbra;
    }
    if (outside) {
      EXPECT_EQ(mask, 1.0f) << "open at " << x.x << ", " << x.z;
      ++lit;
    }
  });
  EXPECT_GT(n, 3000);
  EXPECT_GT(umbra, 50);
  EXPECT_GT(lit, 3000);
  std::printf(
      "[ shadowmask ] %d floor texels, %d umbra, %d open; worst |mask E - static| / static "
      "%.2e\n",
      n, umbra, lit, worst);
}

// With bounces, the mixed light's bounced light stays in the light map: the light map with the
// mask is the static light map less the light's exact direct part (the paths draw the same
// random numbers either way, so the indirect sums are the same).
TEST(Shadowmask, BouncedLightStaysInTheLightMap) {
  const Scene scene = occluderScene({{pointLight("lamp", "mixed"), at(kLight)}});
  const Atlas atlas = packAt(scene, 4.0f);
  BakeOptions options;
  options.samples = 16;
  const BakeResult baked = bakeWith(scene, atlas, options, false);
  const BakeResult masked = bakeWith(scene, atlas, options, true);
  double indirect = 0.0;
  forFloorTexels(masked, [&](std::size_t p, std::size_t i, const glm::vec3& x) {
    const glm::vec3 m = masked.pages[p].irradianceOverPi[i];
    const double direct = masked.pages[p].shadowMask[i].x * analyticOverPi(kLight, x);
    const double expected = baked.pages[p].irradianceOverPi[i].r;
    EXPECT_NEAR(m.r + direct, expected, 1e-3 * expected + 1e-6) << "at " << x.x << ", " << x.z;
    EXPECT_EQ(masked.pages[p].sampledOverPi[i], baked.pages[p].sampledOverPi[i]);
    indirect += m.r;
  });
  EXPECT_GT(indirect, 0.0);  // light bounced off the cube reaches the floor
}

// A light with a size: a penumbra between 0 and 1 round the umbra, and the floor's mean of mask x
// analytic light is the static light map's (different random streams: within noise).
TEST(Shadowmask, SizedLightGivesAPenumbra) {
  const glm::vec3 above(0.0f, 4.0f, 0.0f);
  const Scene scene = occluderScene({{pointLight("soft", "mixed", 0.5), at(above)}});
  const Atlas atlas = packAt(scene, kTexelsPerUnit);
  BakeOptions options = directOnly();
  options.samples = 64;
  const BakeResult baked = bakeWith(scene, atlas, options, false);
  const BakeResult masked = bakeWith(scene, atlas, options, true);
  int between = 0;
  double product = 0.0, expected = 0.0, penumbraProduct = 0.0, penumbraExpected = 0.0;
  forFloorTexels(masked, [&](std::size_t p, std::size_t i, const glm::vec3& x) {
    const float mask = masked.pages[p].shadowMask[i].x;
    EXPECT_GE(mask, 0.0f);
    EXPECT_LE(mask, 1.0f);
    if (mask > 0.05f && mask < 0.95f) {
      ++between;
      penumbraProduct += mask * analyticOverPi(above, x);
      penumbraExpected += baked.pages[p].irradianceOverPi[i].r;
    }
    product += mask * analyticOverPi(above, x);
    expected += baked.pages[p].irradianceOverPi[i].r;
    // The disk's rays all pass through the cube within 0.15 m of the floor's centre.
    const float m = std::max(std::abs(x.x), std::abs(x.z));
    if (m < 0.15f) {
      EXPECT_EQ(mask, 0.0f) << "umbra at " << x.x << ", " << x.z;
    }
    if (m > 1.5f) {
      EXPECT_EQ(mask, 1.0f) << "open at " << x.x << ", " << x.z;
    }
  });
  EXPECT_GT(between, 100);
  EXPECT_NEAR(product, expected, 0.01 * expected);
  // The penumbra alone (noise of 64 disk points per texel, two streams): within 3%.
  EXPECT_NEAR(penumbraProduct, penumbraExpected, 0.03 * penumbraExpected);
  std::printf(
      "[ shadowmask ] sized light: %d penumbra texels; floor sum mask E %.6g, static %.6g; "
      "penumbra %.6g, static %.6g\n",
      between, product, expected, penumbraProduct, penumbraExpected);
}

// Five mixed lights: four get channels in order, the fifth bakes static with a warning naming
// it, and its light map is that of the fifth light alone.
TEST(Shadowmask, FifthMixedLightBakesStaticWithAWarning) {
  std::vector<std::pair<nlohmann::json, nlohmann::json>> lights;
  const char* names[] = {"a", "b", "c", "d", "fifth"};
  for (int k = 0; k < 5; ++k)
    lights.push_back({pointLight(names[k], "mixed"), at(glm::vec3(k - 2.0f, 3.0f, 1.5f))});
  const Scene scene = occluderScene(lights);
  const Scene fifthOnly = occluderScene({{pointLight("fifth", "baked"), lights[4].second}});
  const Atlas atlas = packAt(scene, 4.0f);
  const BakeResult masked = bakeWith(scene, atlas, directOnly(), true);
  const BakeResult alone = bakeWith(fifthOnly, atlas, directOnly(), false);
  EXPECT_EQ(masked.shadowMaskLights, (std::vector<int>{0, 1, 2, 3}));
  bool warned = false;
  for (const std::string& w : masked.warnings)
    warned = warned || (w.find("more than 4 mixed lights") != std::string::npos &&
                        w.find("\"fifth\"") != std::string::npos);
  EXPECT_TRUE(warned);
  forFloorTexels(masked, [&](std::size_t p, std::size_t i, const glm::vec3&) {
    EXPECT_EQ(masked.pages[p].irradianceOverPi[i], alone.pages[p].irradianceOverPi[i]);
  });
}

// Without the option a mixed light bakes as a baked one, to the byte, and no mask is made.
TEST(Shadowmask, OffLeavesTheLightMapAsItWas) {
  const Scene mixed = occluderScene({{pointLight("l", "mixed", 0.3), at(kLight)}});
  const Scene plain = occluderScene({{pointLight("l", "baked", 0.3), at(kLight)}});
  const Atlas atlas = packAt(plain, 4.0f);
  BakeOptions options;
  options.samples = 8;
  const BakeResult a = bakeWith(mixed, atlas, options, false);
  const BakeResult b = bakeWith(plain, atlas, options, false);
  const BakeResult c = bakeWith(plain, atlas, options, true);  // no mixed light: no mask
  ASSERT_EQ(a.pages.size(), b.pages.size());
  for (std::size_t p = 0; p < a.pages.size(); ++p) {
    const auto& x = a.pages[p].irradianceOverPi;
    ASSERT_EQ(x.size(), b.pages[p].irradianceOverPi.size());
    EXPECT_EQ(std::memcmp(x.data(), b.pages[p].irradianceOverPi.data(), x.size() * sizeof(x[0])),
              0);
    EXPECT_EQ(std::memcmp(x.data(), c.pages[p].irradianceOverPi.data(), x.size() * sizeof(x[0])),
              0);
    EXPECT_TRUE(a.pages[p].shadowMask.empty());
    EXPECT_TRUE(c.pages[p].shadowMask.empty());
  }
}

// The clean-up dilates the mask into the gutters with the light map: every uncovered texel next
// to a covered one holds the mask of one of its covered neighbours, and values stay in [0, 1].
TEST(Shadowmask, CleanUpDilatesTheMask) {
  const Scene scene = occluderScene({{pointLight("l", "mixed", 0.3), at(kLight)}});
  const Atlas atlas = packAt(scene, kTexelsPerUnit);
  BakeOptions options = directOnly();
  options.samples = 16;
  BakeResult r = bakeWith(scene, atlas, options, true);
  cleanLightmaps(scene, atlas, r);
  int checked = 0;
  for (const LightmapPage& page : r.pages) {
    ASSERT_EQ(page.shadowMask.size(), page.covered.size());
    for (int y = 0; y < page.height; ++y)
      for (int x = 0; x < page.width; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * page.width + x;
        const glm::vec4 m = page.shadowMask[i];
        for (int c = 0; c < 4; ++c) {
          EXPECT_GE(m[c], 0.0f);
          EXPECT_LE(m[c], 1.0f);
        }
        if (page.covered[i]) continue;
        bool nextToCovered = false, matches = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= page.width || yy >= page.height) continue;
            const std::size_t j = static_cast<std::size_t>(yy) * page.width + xx;
            if (!page.covered[j]) continue;
            nextToCovered = true;
            matches = matches || page.shadowMask[j] == m;
          }
        if (!nextToCovered) continue;
        EXPECT_TRUE(matches) << "gutter texel " << x << ", " << y;
        ++checked;
      }
  }
  EXPECT_GT(checked, 50);
}

// Written and read back: shadowmask_0.png in the .glb, the materials' shadowMaskTexture, the
// light's channel; `render` draws the mixed light live times the mask, which shows what the
// static bake of the same light shows (8-bit mask and light map: within 1% on the mean, and
// most pixels within 3%).
TEST(Shadowmask, WrittenReadBackAndRendered) {
  const Scene scene = occluderScene({{pointLight("lamp", "mixed"), at(kLight)}});
  const Atlas atlas = packAt(scene, kTexelsPerUnit);
  const std::filesystem::path dir = tempDir("shadowmask");
  auto bakeTo = [&](bool shadowmask, const char* name) {
    BakeResult r = bakeWith(scene, atlas, directOnly(), shadowmask);
    const PostStats post = cleanLightmaps(scene, atlas, r);
    BakeOutputOptions out;
    out.folder = dir / name;
    out.sceneName = name;
    writeOutputs(
        scene, encodeBakeOutputs(scene, atlas, measureAtlas(scene, atlas, PackOptions{}.padding), r,
                                 &post, out, {}));
    return loadScene(dir / name / (std::string(name) + ".glb"));
  };
  const Scene baked = bakeTo(false, "baked");
  const Scene masked = bakeTo(true, "masked");
  EXPECT_TRUE(std::filesystem::exists(dir / "masked" / "shadowmask_0.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "baked" / "shadowmask_0.png"));
  ASSERT_EQ(masked.lights.size(), 1u);
  EXPECT_EQ(masked.lights[0].shadowMaskChannel, 0);
  EXPECT_EQ(masked.lights[0].mode, LightMode::Mixed);
  EXPECT_EQ(baked.lights[0].shadowMaskChannel, -1);
  for (const Material& m : masked.materials) {
    if (m.lightmapTexture.image >= 0) {
      EXPECT_GE(m.shadowMaskTexture.image, 0) << m.name;
    }
  }
  for (const Material& m : baked.materials) EXPECT_LT(m.shadowMaskTexture.image, 0) << m.name;

  RenderOptions options;
  options.width = 160;
  options.height = 120;
  options.view = RenderView::Lightmap;
  options.autoCamera = true;
  const RenderResult a = render(baked, options), b = render(masked, options);
  ASSERT_EQ(a.linear.size(), b.linear.size());
  double sumA = 0.0, sumB = 0.0;
  int close = 0, pixels = 0, dark = 0;
  for (std::size_t i = 0; i < a.linear.size(); ++i) {
    if (a.coverage[i] < 1.0f) continue;
    const double va = luminance(a.linear[i]), vb = luminance(b.linear[i]);
    sumA += va, sumB += vb;
    ++pixels;
    if (std::abs(va - vb) <= 0.03 * std::max(va, 1e-3)) ++close;
    if (va < 1e-4) ++dark;
  }
  ASSERT_GT(pixels, 1000);
  EXPECT_GT(dark, 20);  // the shadow is in view
  EXPECT_NEAR(sumB / sumA, 1.0, 0.01);
  EXPECT_GT(close, 0.95 * pixels);
  std::printf("[ shadowmask ] render: mean masked / static %.5f, %d of %d pixels within 3%%\n",
              sumB / sumA, close, pixels);
  removeTempDirUnlessFailed(dir, ::testing::Test::HasFailure());
}

}  // namespace
}  // namespace lightbake::test

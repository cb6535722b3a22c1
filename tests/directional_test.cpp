// Directional light maps (BakeOptions::directional, directional.h): the L1 / L0 ratio r of the
// incoming radiance per texel, tested against what one delta light and a uniform sky give
// analytically, and the reconstruction g(n) / g(N) against its delta-light formula and the
// cosine law where the two agree.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/gtc/quaternion.hpp>

#include <lightbake/directional.h>
#include <lightbake/post.h>

#include "bake_test_util.h"
#include "core/math.h"

namespace lightbake::test {
namespace {

const glm::vec3 kUp(0.0f, 1.0f, 0.0f);

GltfBuilder floorOnly() {
  GltfBuilder b;
  MeshData floor = gridPlane(4, 4, 1.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(2.0f, 0.0f, 2.0f);
  b.addNode({{"mesh", b.addMesh({floor})}});
  return b;
}

// A directional light travelling along (sin t, -cos t, 0): t degrees from straight down.
void addSun(GltfBuilder& b, double tiltDegrees, double lux) {
  const double tilt = tiltDegrees * kPi / 180.0;
  const glm::dquat down(0.70710678, -0.70710678, 0.0, 0.0);  // w, x, y, z: -Z onto -Y
  const glm::dquat q = glm::angleAxis(tilt, glm::dvec3(0, 0, 1)) * down;
  addLight(b, {{"type", "directional"}, {"intensity", lux}}, {{"rotation", {q.x, q.y, q.z, q.w}}});
}

glm::vec3 towardsSun(double tiltDegrees) {
  const double tilt = tiltDegrees * kPi / 180.0;
  return -glm::vec3(static_cast<float>(std::sin(tilt)), static_cast<float>(-std::cos(tilt)), 0.0f);
}

double degreesBetween(const glm::vec3& a, const glm::vec3& b) {
  const double c = glm::dot(glm::normalize(a), glm::normalize(b));
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi;
}

// A unit normal tilted `degrees` from up, towards +X (0) or +Z (90 around), `azimuth` degrees.
glm::vec3 tilted(double degrees, double azimuth) {
  const double t = degrees * kPi / 180.0, a = azimuth * kPi / 180.0;
  return glm::vec3(static_cast<float>(std::sin(t) * std::cos(a)), static_cast<float>(std::cos(t)),
                   static_cast<float>(std::sin(t) * std::sin(a)));
}

BakeOptions directionalOptions(BakeOptions o = directOnly()) {
  o.directional = true;
  return o;
}

TEST(Directional, OneDeltaLightGivesItsDirection) {
  for (double tilt : {0.0, 40.0}) {
    GltfBuilder b = floorOnly();
    addSun(b, tilt, 1000.0);
    const Scene scene = loadBuilt(b);
    Baked baked = bakeScene(scene, 4.0f, directionalOptions());
    cleanLightmaps(scene, baked.atlas, baked.result);
    const glm::vec3 l = towardsSun(tilt);
    const int n = forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
      const glm::vec3 r = t.lightmap->directional[t.index];
      EXPECT_LT(degreesBetween(r, l), 1.0) << "tilt " << tilt;
      EXPECT_NEAR(glm::length(r), 1.0f, 1e-3f);
    });
    EXPECT_GT(n, 100);
  }
}

// Light straight down on an upward floor: E/pi(n) = F ((1 + cos t) / 2)^3 for n tilted by t
// (directional.h); at t = 0 that is the cosine law's F = lux / pi.
TEST(Directional, ReconstructionOfADeltaLightForTiltedNormals) {
  const double lux = 1000.0;
  GltfBuilder b = floorOnly();
  addSun(b, 0.0, lux);
  const Scene scene = loadBuilt(b);
  Baked baked = bakeScene(scene, 4.0f, directionalOptions());
  cleanLightmaps(scene, baked.atlas, baked.result);
  forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
    const glm::vec3 r = t.lightmap->directional[t.index];
    const double flat = t.lightmap->irradianceOverPi[t.index].g;
    EXPECT_NEAR(flat, lux / kPi, 0.02 * lux / kPi);  // the cosine law at 0 degrees
    for (double degrees : {0.0, 30.0, 60.0})
      for (double azimuth : {0.0, 135.0}) {
        const double expected =
            lux / kPi * std::pow((1.0 + std::cos(degrees * kPi / 180.0)) / 2, 3);
        const double got = flat * directionalScale(r, kUp, tilted(degrees, azimuth));
        EXPECT_NEAR(got, expected, 0.02 * expected) << degrees << " degrees";
      }
  });
}

// An oblique light (40 degrees): the reconstruction for the normal facing it and for one tilted
// away, against F ((1 + n.l) / (1 + N.l))^3.
TEST(Directional, ReconstructionOfAnObliqueDeltaLight) {
  const double lux = 1000.0, tilt = 40.0;
  GltfBuilder b = floorOnly();
  addSun(b, tilt, lux);
  const Scene scene = loadBuilt(b);
  Baked baked = bakeScene(scene, 4.0f, directionalOptions());
  const glm::vec3 l = towardsSun(tilt);
  const glm::vec3 normals[] = {l, kUp, tilted(30.0, 180.0), tilted(60.0, 90.0)};
  forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
    const glm::vec3 r = t.lightmap->directional[t.index];
    const double flat = t.lightmap->irradianceOverPi[t.index].g;
    EXPECT_NEAR(flat, lux * std::cos(tilt * kPi / 180.0) / kPi, 1e-3 * lux);
    for (const glm::vec3& n : normals) {
      const double expected = flat * std::pow((1.0 + glm::dot(n, l)) / (1.0 + glm::dot(kUp, l)), 3);
      EXPECT_NEAR(flat * directionalScale(r, kUp, n), expected, 0.02 * expected);
    }
  });
}

// A uniform sky over an open floor: M1 / M0 = N / 2 (the hemisphere's own first moment over its
// solid angle: pi L N / 2 pi L), so no L1 along the surface, within the noise.
TEST(Directional, UniformSkyHasNoTangentialL1) {
  GltfBuilder b = floorOnly();
  const Scene scene = loadBuilt(b);
  BakeOptions o;
  o.bounces = 0;
  o.samples = 256;
  o.skyRadiance = glm::vec3(1.0f);
  Baked baked = bakeScene(scene, 4.0f, directionalOptions(o));
  cleanLightmaps(scene, baked.atlas, baked.result);
  glm::dvec3 mean(0.0);
  int n = 0, far = 0;
  forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
    const glm::vec3 r = t.lightmap->directional[t.index];
    mean += glm::dvec3(r);
    ++n;
    // Per texel, after the filter: tangential within 0.05, normal 0.5 within 0.05.
    if (std::hypot(r.x, r.z) > 0.05f || std::abs(r.y - 0.5f) > 0.05f) ++far;
  });
  ASSERT_GT(n, 100);
  mean /= n;
  EXPECT_LT(std::hypot(mean.x, mean.z), 0.01);
  EXPECT_NEAR(mean.y, 0.5, 0.01);
  EXPECT_LE(far, n / 50) << "texels off by more than 0.05";
}

// The flat light map is the same to the byte with directional light maps on.
TEST(Directional, FlatLightMapUnchanged) {
  GltfBuilder b = floorOnly();
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, glm::vec3(0.0f, 1.0f, 0.0f))})}});
  addSun(b, 30.0, 1000.0);
  const Scene scene = loadBuilt(b);
  BakeOptions o;
  o.samples = 16;
  o.skyRadiance = glm::vec3(0.5f);
  Baked flat = bakeScene(scene, 4.0f, o);
  Baked directional = bakeScene(scene, 4.0f, directionalOptions(o));
  ASSERT_EQ(flat.result.pages.size(), directional.result.pages.size());
  for (std::size_t p = 0; p < flat.result.pages.size(); ++p) {
    EXPECT_TRUE(flat.result.pages[p].directional.empty());
    EXPECT_EQ(flat.result.pages[p].irradianceOverPi, directional.result.pages[p].irradianceOverPi);
    EXPECT_EQ(flat.result.pages[p].directional.size(), 0u);
    EXPECT_EQ(directional.result.pages[p].directional.size(),
              directional.result.pages[p].irradianceOverPi.size());
  }
  cleanLightmaps(scene, flat.atlas, flat.result);
  cleanLightmaps(scene, directional.atlas, directional.result);
  for (std::size_t p = 0; p < flat.result.pages.size(); ++p)
    EXPECT_EQ(flat.result.pages[p].irradianceOverPi, directional.result.pages[p].irradianceOverPi);
}

// A box's shadow under a sun and a dim sky: lit texels' r points at the sun, shadowed ones' r is
// the sky's less the box overhead, and the filter does not carry one into the other across the
// shadow's edge. Under the box's middle the sky without the box's 0.8 sr (a 1 m square 1 m
// up) has r.y = (pi - 0.75) / (2 pi - 0.8) = 0.44 (the box's projected solid angle 0.75 taken
// as a cone's), where the open sky's is 0.5 and the sun's 1.
TEST(Directional, NoBleedAcrossAShadowEdge) {
  GltfBuilder b = floorOnly();
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, glm::vec3(0.0f, 1.5f, 0.0f))})}});
  addSun(b, 0.0, 1000.0);
  const Scene scene = loadBuilt(b);
  BakeOptions o;
  o.bounces = 0;
  o.samples = 256;
  o.skyRadiance = glm::vec3(0.5f);
  Baked baked = bakeScene(scene, 8.0f, directionalOptions(o));
  cleanLightmaps(scene, baked.atlas, baked.result);
  int lit = 0, shadowed = 0;
  double shadowedMean = 0.0;
  forEachTexelOn(baked, kFloor, [&](const TexelView& t) {
    const glm::vec3 r = t.lightmap->directional[t.index];
    const float edge = std::max(std::abs(t.position.x), std::abs(t.position.z));
    // Lit, up to the texel beside the edge: the sun's 1000 / pi against the sky's 0.5 x
    // (cosine-weighted) 1: r within 0.01 of up.
    if (edge > 0.5f + 0.07f && edge < 1.8f) {
      EXPECT_GT(r.y, 0.99f) << t.position.x << " " << t.position.z;
      ++lit;
    } else if (edge < 0.5f - 0.07f) {
      // Shadowed, up to the texel beside the edge: never the open sky's 0.5 and more, as the
      // sun's r would make it.
      EXPECT_LT(r.y, 0.5f) << t.position.x << " " << t.position.z;
      shadowedMean += r.y;
      ++shadowed;
    }
  });
  EXPECT_GT(lit, 100);
  ASSERT_GT(shadowed, 30);
  EXPECT_NEAR(shadowedMean / shadowed, 0.45, 0.02);
}

}  // namespace
}  // namespace lightbake::test

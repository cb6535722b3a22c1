// Light probes (probes.h): placement and validity, the L2 SH of incoming radiance against known
// answers (a furnace, a lit red wall), interpolation, probes.json, thread independence.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/probes.h>
#include <lightbake/unwrap.h>

#include "test_scenes.h"
#include "trace/ray_tracer.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;

// A closed box facing inwards (half size `half`), of one material.
MeshData inwardBox(float half, int material) {
  MeshData box = makeCube(half);
  for (std::size_t i = 0; i < box.indices.size(); i += 3)
    std::swap(box.indices[i + 1], box.indices[i + 2]);
  for (glm::vec3& n : box.normals) n = -n;
  box.material = material;
  return box;
}

int diffuse(GltfBuilder& b, glm::vec3 albedo) {
  return b.addMaterial(
      {{"pbrMetallicRoughness",
        {{"baseColorFactor", {albedo.r, albedo.g, albedo.b, 1.0}}, {"metallicFactor", 0.0}}}});
}

// Furnace: every wall emits L and reflects rho, so radiance is L / (1 - rho) in every direction.
Scene furnace(double rho, double radiance) {
  GltfBuilder b;
  const int m = b.addMaterial(
      {{"pbrMetallicRoughness",
        {{"baseColorFactor", {rho, rho, rho, 1.0}}, {"metallicFactor", 0.0}}},
       {"emissiveFactor", {1.0, 1.0, 1.0}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", radiance}}}}}});
  b.json()["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  b.addNode({{"mesh", b.addMesh({inwardBox(1.0f, m)})}});
  return loadBuilt(b, "probes_furnace");
}

ProbeSet bakePoints(const Scene& scene, std::vector<glm::vec3> points, int samples,
                    int threads = 0) {
  ProbeOptions po;
  po.placement = ProbePlacement::Points;
  po.points = std::move(points);
  po.samples = samples;
  BakeOptions bo;
  bo.threads = threads;
  return bakeProbes(scene, po, bo);
}

TEST(Probes, FurnaceReadsItsRadianceInL0AndNothingInL1L2) {
  const double rho = 0.5, radiance = 1.0, expected = radiance / (1.0 - rho);
  const Scene scene = furnace(rho, radiance);
  const ProbeSet set = bakePoints(scene, {{0, 0, 0}, {0.3f, -0.2f, 0.5f}}, 16384);
  ASSERT_EQ(set.probes.size(), 2u);
  EXPECT_EQ(set.invalid, 0u);
  const float l00 = static_cast<float>(expected) / 0.282095f;  // L Y00 x 4 pi
  for (const Probe& p : set.probes) {
    ASSERT_TRUE(p.valid);
    for (int c = 0; c < 3; ++c) {
      // L0 decodes to the radiance: L00 Y00 = L within 3%.
      EXPECT_NEAR(p.sh[0][c] * 0.282095f, expected, 0.03 * expected);
      // Higher bands: the sampling's noise only (about 1% of L00 at 16384 rays).
      for (int k = 1; k < 9; ++k) EXPECT_LT(std::abs(p.sh[k][c]), 0.05f * l00) << "k " << k;
    }
    // Irradiance over pi for any normal is the radiance too.
    for (glm::vec3 n : {glm::vec3(0, 1, 0), glm::vec3(1, 0, 0), glm::normalize(glm::vec3(1))})
      EXPECT_NEAR(shIrradianceOverPi(p.sh, n).g, expected, 0.05 * expected);
  }
}

// A white room (albedo 0.7), a red wall at x = +0.98 facing the room, lit by a spot light at
// x = 0.5 aimed at it; the probe stands behind the spot (outside its cone), so all it gets is
// the walls' light, the red patch's most.
Scene redWallRoom() {
  GltfBuilder b;
  const int white = diffuse(b, glm::vec3(0.7f)), red = diffuse(b, glm::vec3(0.9f, 0.05f, 0.05f));
  b.addNode({{"mesh", b.addMesh({inwardBox(1.0f, white)})}});
  // makeQuad faces +Y; turned by +90 degrees about Z it faces -X.
  const float s = std::sqrt(0.5f);
  b.addNode({{"mesh", b.addMesh({makeQuad(1.9f, red)})},
             {"translation", {0.98, 0.0, 0.0}},
             {"rotation", {0.0, 0.0, s, s}}});
  // Spot lights shine along -Z; -90 degrees about Y turns that to +X.
  addLight(b,
           {{"type", "spot"},
            {"intensity", 20.0},
            {"spot", {{"innerConeAngle", 0.4}, {"outerConeAngle", 0.6}}}},
           {{"translation", {0.5, 0.0, 0.0}}, {"rotation", {0.0, -s, 0.0, s}}});
  return loadBuilt(b, "probes_red_wall");
}

TEST(Probes, NextToALitRedWallL1PointsAtItInRed) {
  const Scene scene = redWallRoom();
  const ProbeSet set = bakePoints(scene, {{0.2f, 0, 0}}, 4096);
  ASSERT_TRUE(set.probes[0].valid);
  const ShCoefficients& sh = set.probes[0].sh;
  // L1 as a vector per channel: (L11, L1-1, L10) = (x, y, z) x 0.488603 x integral of L w.
  const glm::vec3 redL1(sh[3].r, sh[1].r, sh[2].r), greenL1(sh[3].g, sh[1].g, sh[2].g);
  ASSERT_GT(glm::length(redL1), 0.0f);
  const float degrees =
      glm::degrees(std::acos(glm::dot(glm::normalize(redL1), glm::vec3(1, 0, 0))));
  EXPECT_LT(degrees, 15.0f) << "red L1 " << redL1.x << " " << redL1.y << " " << redL1.z;
  EXPECT_GT(redL1.x, 3.0f * std::abs(greenL1.x));
  EXPECT_GT(sh[0].r, 1.5f * sh[0].g);  // red dominant in L0 too
  // Irradiance facing the wall is redder and brighter than facing away.
  const glm::vec3 toWall = shIrradianceOverPi(sh, glm::vec3(1, 0, 0));
  const glm::vec3 away = shIrradianceOverPi(sh, glm::vec3(-1, 0, 0));
  EXPECT_GT(toWall.r, 2.0f * away.r);
}

// A room (half size 2) holding a solid box (half size 0.5 centred at (0.5, -1.5, 0), standing on
// the floor): on a 0.25 m grid, no probe inside the box's volume is valid, and those in the open
// away from every surface are.
TEST(Probes, NoValidProbeInsideGeometry) {
  GltfBuilder b;
  const int white = diffuse(b, glm::vec3(0.7f));
  b.addNode({{"mesh", b.addMesh({inwardBox(2.0f, white)})}});
  const glm::vec3 centre(0.5f, -1.5f, 0.0f);
  MeshData box = makeCube(0.5f, centre, white);
  b.addNode({{"mesh", b.addMesh({box})}});
  addLight(b, {{"type", "point"}, {"intensity", 50.0}}, {{"translation", {0.0, 1.5, 0.0}}});
  const Scene scene = loadBuilt(b, "probes_solid_box");
  ProbeOptions po;
  po.placement = ProbePlacement::Grid;
  po.spacing = 0.25f;
  po.samples = 64;
  const ProbeSet set = bakeProbes(scene, po, BakeOptions{});
  ASSERT_EQ(set.counts, glm::ivec3(16));
  int inside = 0, insideValid = 0, open = 0, openInvalid = 0;
  for (const Probe& p : set.probes) {
    const glm::vec3 d = glm::abs(p.position - centre);
    if (d.x < 0.5f && d.y < 0.5f && d.z < 0.5f) {
      ++inside;
      insideValid += p.valid ? 1 : 0;
      continue;
    }
    // In the open: more than the minimum distance from the room's walls and the box.
    const glm::vec3 a = glm::abs(p.position);
    const float toRoom = 2.0f - std::max({a.x, a.y, a.z});
    const glm::vec3 out = glm::max(d - glm::vec3(0.5f), glm::vec3(0.0f));
    if (toRoom > 0.1f && glm::length(out) > 0.1f) {
      ++open;
      openInvalid += p.valid ? 0 : 1;
    }
  }
  EXPECT_EQ(inside, 64);  // 4 x 4 x 4 cell centres inside the box
  EXPECT_EQ(insideValid, 0);
  EXPECT_GT(open, 3000);
  EXPECT_EQ(openInvalid, 0);
  EXPECT_EQ(set.invalid, static_cast<std::size_t>(inside));
}

TEST(Probes, SameBytesAtOneAndTwoThreads) {
  const Scene scene = redWallRoom();
  const std::vector<glm::vec3> points = {{0.2f, 0, 0}, {-0.5f, 0.5f, 0.2f}, {0, -0.9f, 0.3f}};
  const ProbeSet one = bakePoints(scene, points, 256, 1);
  const ProbeSet two = bakePoints(scene, points, 256, 2);
  EXPECT_EQ(probesJson(one), probesJson(two));
}

TEST(Probes, TrilinearLeavesInvalidCornersOut) {
  ProbeSet set;
  set.placement = ProbePlacement::Grid;
  set.counts = glm::ivec3(2, 2, 2);
  set.spacing = 1.0f;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) {
        Probe p;
        p.position = glm::vec3(i, j, k);
        p.sh[0] = glm::vec3(static_cast<float>(i));  // L0 = x
        set.probes.push_back(p);
      }
  EXPECT_NEAR(interpolateProbes(set, {0.25f, 0.5f, 0.5f})[0].r, 0.25f, 1e-6f);
  // Corner (1, 0, 0) invalid: the other seven, renormalized.
  set.probes[1].valid = false;
  set.probes[1].sh[0] = glm::vec3(100.0f);
  const glm::vec3 p(0.25f, 0.5f, 0.5f);
  // Weights: x 0.75 / 0.25, y and z 0.5: corner (1,0,0) had 0.25 x 0.25 = 0.0625.
  const float expected = (0.25f - 0.0625f) / (1.0f - 0.0625f);
  EXPECT_NEAR(interpolateProbes(set, p)[0].r, expected, 1e-6f);
  // Outside the grid: clamped to its faces.
  EXPECT_NEAR(interpolateProbes(set, {5.0f, 0.0f, 1.0f})[0].r, 1.0f, 1e-6f);
}

TEST(Probes, AutoPlacementStaysUnderItsLimitAndJsonRoundTrips) {
  const Scene scene = redWallRoom();
  ProbeOptions po;
  po.maxAutoProbes = 100;
  po.samples = 16;
  const ProbeSet set = bakeProbes(scene, po, BakeOptions{});
  EXPECT_LE(set.probes.size(), 100u);
  EXPECT_GT(set.probes.size(), 30u);
  const fs::path dir = tempDir("probes_json");
  const fs::path file = dir / "probes.json";
  writeText(file, probesJson(set));
  const ProbeSet back = readProbesJson(file);
  EXPECT_EQ(probesJson(back).size() > 0, true);
  ASSERT_EQ(back.probes.size(), set.probes.size());
  EXPECT_EQ(back.counts, set.counts);
  for (std::size_t i = 0; i < set.probes.size(); ++i) {
    EXPECT_EQ(back.probes[i].valid, set.probes[i].valid);
    EXPECT_EQ(back.probes[i].sh[4], set.probes[i].sh[4]);
  }
  writeText(dir / "bad.json", "{\"points\": [[1, 2]]}");
  try {
    readProbePoints(dir / "bad.json");
    ADD_FAILURE() << "a point of two coordinates was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("points[0]"), std::string::npos) << e.what();
  }
  writeText(dir / "good.json", "[[1, 2, 3], [0, 0.5, -1]]");
  EXPECT_EQ(readProbePoints(dir / "good.json").size(), 2u);
  fs::remove_all(dir);
}

TEST(Probes, BadOptionsNameTheirField) {
  const Scene scene = redWallRoom();
  ProbeOptions po;
  po.placement = ProbePlacement::Grid;
  po.spacing = 0.0f;
  try {
    bakeProbes(scene, po, BakeOptions{});
    ADD_FAILURE() << "spacing 0 was taken";
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.option, "ProbeOptions::spacing");
  }
  po.spacing = 1e-4f;
  EXPECT_THROW(bakeProbes(scene, po, BakeOptions{}), OptionsError);
}

// The output set: probes.json before report.json, the .glb's scenes naming it, report.json's
// "probes"; without probes none of them, and the other files the same bytes.
TEST(Probes, OutputsNameTheProbesFileOnlyWhenBaked) {
  const Scene scene = redWallRoom();
  UnwrapOptions uo;
  uo.texelsPerUnit = 4.0f;
  const Atlas atlas = pack(scene, unwrap(scene, uo), PackOptions{});
  const AtlasStats stats = measureAtlas(scene, atlas, PackOptions{}.padding);
  BakeOptions bo;
  bo.samples = 4;
  const BakeResult baked = bake(scene, atlas, bo);
  ProbeOptions po;
  po.maxAutoProbes = 27;
  po.samples = 16;
  const ProbeSet probes = bakeProbes(scene, po, bo);
  BakeOutputOptions with, without;
  with.folder = without.folder = "/tmp/unused";
  with.probes = &probes;
  const OutputFiles a = encodeBakeOutputs(scene, atlas, stats, baked, nullptr, with, {});
  const OutputFiles b = encodeBakeOutputs(scene, atlas, stats, baked, nullptr, without, {});
  ASSERT_EQ(a.files.size(), b.files.size() + 1);
  const PendingFile& json = a.files[a.files.size() - 2];
  EXPECT_EQ(json.path.filename(), "probes.json");
  EXPECT_EQ(std::string(json.bytes.begin(), json.bytes.end()), probesJson(probes));
  auto text = [](const PendingFile& f) { return std::string(f.bytes.begin(), f.bytes.end()); };
  const std::string reference = "\"probes\":{\"uri\":\"probes.json\"}";
  EXPECT_NE(text(a.files[0]).find(reference), std::string::npos);
  EXPECT_EQ(text(b.files[0]).find("probes"), std::string::npos);
  EXPECT_NE(text(a.files.back()).find("\"invalid\""), std::string::npos);
  EXPECT_EQ(text(b.files.back()).find("\"probes\""), std::string::npos);
  for (std::size_t i = 1; i + 1 < b.files.size(); ++i)
    EXPECT_EQ(a.files[i].bytes, b.files[i].bytes);
}

// An independent check that a valid probe is not inside geometry: along each of the 6 axis
// directions, the first face hit (if any) must be seen from its front or be double-sided.
// Returns the number of valid probes that fail it.
int validProbesSeeingBackFaces(const Scene& scene, const ProbeSet& set) {
  RayTracer tracer(scene, /*bake=*/true);
  int failing = 0;
  const glm::vec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const Probe& p : set.probes) {
    if (!p.valid) continue;
    for (const glm::vec3& w : axes) {
      const RayTracer::Hit hit =
          tracer.intersect(p.position, w, 0.0f, std::numeric_limits<float>::infinity());
      if (hit.triangle < 0) continue;
      const glm::uvec3 t = scene.triangles[static_cast<std::size_t>(hit.triangle)];
      const glm::vec3 n = glm::cross(scene.positions[t.y] - scene.positions[t.x],
                                     scene.positions[t.z] - scene.positions[t.x]);
      const bool twoSided =
          scene.materials[scene.triangleMaterial[static_cast<std::size_t>(hit.triangle)]]
              .doubleSided;
      if (glm::dot(n, w) > 0 && !twoSided) {
        ++failing;
        break;
      }
    }
  }
  return failing;
}

// The bundled example: its probes counted and timed (printed for the report), none of the valid
// ones inside geometry by the axis check, and most valid.
TEST(Probes, CornellBoxExample) {
  const Scene scene = loadScene(sourceDir() / "examples" / "cornell_box.gltf");
  ProbeOptions po;
  po.samples = 256;
  const ProbeSet set = bakeProbes(scene, po, BakeOptions{});
  std::printf("cornell_box: %zu probes (%d x %d x %d, spacing %.4f m), %zu invalid, %.2f s\n",
              set.probes.size(), set.counts.x, set.counts.y, set.counts.z, set.spacing, set.invalid,
              set.seconds);
  EXPECT_LE(set.probes.size(), 2048u);
  EXPECT_GT(set.probes.size() - set.invalid, set.probes.size() / 2);
  EXPECT_EQ(validProbesSeeingBackFaces(scene, set), 0);
}

// zdm2 from ../shared when it is there (skipped otherwise): the same counts and check.
TEST(Probes, Zdm2WhenPresent) {
  const fs::path file = sharedScenes() / "zdm2" / "zdm2.glb";
  if (!fs::exists(file)) GTEST_SKIP() << file.string() << " is absent: zdm2 probes not counted";
  const Scene scene = loadScene(file);
  ProbeOptions po;
  po.samples = 64;
  BakeOptions bo;
  bo.skyRadiance = glm::vec3(1.0f);
  bo.bounces = 1;
  const ProbeSet set = bakeProbes(scene, po, bo);
  std::printf("zdm2: %zu probes (%d x %d x %d, spacing %.4f m), %zu invalid, %.2f s\n",
              set.probes.size(), set.counts.x, set.counts.y, set.counts.z, set.spacing, set.invalid,
              set.seconds);
  EXPECT_LE(set.probes.size(), 2048u);
  EXPECT_EQ(validProbesSeeingBackFaces(scene, set), 0);
}

}  // namespace
}  // namespace lightbake::test

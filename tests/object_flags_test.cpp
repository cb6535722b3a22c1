// Per-object bake flags (PrimitiveInstance, extras.lightbake castShadows / receiveLightmap /
// contributeGI / lightmapScale, LoadOptions::exclude): what each removes from the bake, against
// bakes of the scene without the object (or with it black), and how they are read.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/post.h>

#include "bake_test_util.h"
#include "core/math.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const glm::vec3 kUp(0.0f, 1.0f, 0.0f);
const json kPointDown = {-0.70710678, 0.0, 0.0, 0.70710678};

// A 4 m floor under a sun straight down (when `sun`), and (when `box`) a 1 m box floating 1 m
// above its middle, whose node has `boxExtras` as extras.lightbake. Albedo 0.5.
GltfBuilder floorAndBox(bool box, const json& boxExtras = json::object(), bool sun = true) {
  const json grey = {{"baseColorFactor", {0.5, 0.5, 0.5, 1.0}}};
  GltfBuilder b;
  MeshData floor = gridPlane(4, 4, 1.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(2.0f, 0.0f, 2.0f);
  floor.material = b.addMaterial({{"name", "floor"}, {"pbrMetallicRoughness", grey}});
  b.addNode({{"name", "floor"}, {"mesh", b.addMesh({floor}, "floor")}});
  if (box) {
    MeshData cube = makeCube(0.5f, glm::vec3(0.0f, 1.5f, 0.0f));
    cube.material = b.addMaterial({{"name", "box"}, {"pbrMetallicRoughness", grey}});
    json node = {{"name", "box"}, {"mesh", b.addMesh({cube}, "box")}};
    if (!boxExtras.empty()) node["extras"]["lightbake"] = boxExtras;
    b.addNode(node);
  }
  if (sun)
    addLight(b, {{"type", "directional"}, {"intensity", 1000.0}}, {{"rotation", kPointDown}});
  return b;
}

// E/pi of the floor at world (x, 0, z), or nothing where no texel is.
std::optional<glm::vec3> floorAt(const Scene& scene, const Baked& baked, float x, float z) {
  const std::optional<TexelView> t = texelAt(scene, baked, {x, 0.0f, z}, kUp);
  if (!t) return std::nullopt;
  return t->value;
}

// Points of the floor on a grid, away from texel-edge ambiguity (texel centres at density 4).
template <typename F>
void forFloorPoints(F f) {
  for (float x = -1.875f; x < 2.0f; x += 0.5f)
    for (float z = -1.875f; z < 2.0f; z += 0.5f) f(x, z);
}

TEST(ObjectFlags, CastShadowsFalseRemovesExactlyItsShadow) {
  const Scene without = loadBuilt(floorAndBox(false));
  const Scene shadowless = loadBuilt(floorAndBox(true, {{"castShadows", false}}));
  const Scene shadowing = loadBuilt(floorAndBox(true));
  ASSERT_FALSE(shadowless.instances[1].castShadows);
  const Baked a = bakeScene(without, 4.0f), b = bakeScene(shadowless, 4.0f),
              c = bakeScene(shadowing, 4.0f);
  int compared = 0, shadowed = 0;
  forFloorPoints([&](float x, float z) {
    const auto va = floorAt(without, a, x, z), vb = floorAt(shadowless, b, x, z),
               vc = floorAt(shadowing, c, x, z);
    ASSERT_TRUE(va && vb && vc);
    // The sun alone: exact, so the same to float rounding.
    EXPECT_NEAR(vb->g, va->g, 1e-4f * va->g) << x << ", " << z;
    ++compared;
    if (vc->g < 0.5f * va->g) ++shadowed;  // the box's shadow where it casts one
  });
  EXPECT_EQ(compared, 64);
  EXPECT_EQ(shadowed, 4);  // the 1 m square under the box: 2 x 2 of the points
  // Its own light map is still baked (it receives light).
  std::size_t boxTexels = 0;
  for (const TexelSamples& s : b.samples)
    for (std::int32_t t : s.triangle)
      if (t >= 0 && shadowless.triangleInstance[static_cast<std::size_t>(t)] == 1) ++boxTexels;
  EXPECT_GT(boxTexels, 0u);
}

// Under a constant sky with bounces: the floor alone reads exactly 1 (every ray escapes to the
// sky), and so does the floor under a box that casts no shadow (no sky hidden, no light off it),
// where a box that does takes sky away under it.
TEST(ObjectFlags, CastShadowsFalseHidesNoSkyAndBouncesNothing) {
  const Scene without = loadBuilt(floorAndBox(false, {}, false));
  const Scene shadowless = loadBuilt(floorAndBox(true, {{"castShadows", false}}, false));
  const Scene shadowing = loadBuilt(floorAndBox(true, {}, false));
  BakeOptions o;
  o.samples = 64;
  o.bounces = 2;
  o.skyRadiance = glm::vec3(1.0f);
  const Baked a = bakeScene(without, 4.0f, o), b = bakeScene(shadowless, 4.0f, o),
              c = bakeScene(shadowing, 4.0f, o);
  int darker = 0;
  forFloorPoints([&](float x, float z) {
    EXPECT_NEAR(floorAt(without, a, x, z)->g, 1.0f, 1e-4f);
    EXPECT_NEAR(floorAt(shadowless, b, x, z)->g, 1.0f, 1e-4f) << x << ", " << z;
    if (floorAt(shadowing, c, x, z)->g < 0.95f) ++darker;
  });
  EXPECT_GE(darker, 4);
}

TEST(ObjectFlags, ReceiveLightmapFalseHasNoUVsAndChangesNothingElse) {
  const Scene plain = loadBuilt(floorAndBox(true));
  const Scene unlit = loadBuilt(floorAndBox(true, {{"receiveLightmap", false}}));
  ASSERT_FALSE(unlit.instances[1].receiveLightmap);
  BakeOptions o;
  o.samples = 1024;
  o.bounces = 2;
  o.skyRadiance = glm::vec3(1.0f);
  const Baked a = bakeScene(plain, 4.0f, o), b = bakeScene(unlit, 4.0f, o);
  const PrimitiveInstance& box = unlit.instances[1];
  for (std::uint32_t t = box.firstTriangle; t < box.firstTriangle + box.triangleCount; ++t)
    EXPECT_EQ(b.atlas.charts.chartOfTriangle[t], -1);
  for (const TexelSamples& s : b.samples)
    for (std::int32_t t : s.triangle)
      if (t >= 0) {
        EXPECT_EQ(unlit.triangleInstance[static_cast<std::size_t>(t)], 0u);
      }
  // The floor: the same light (the box still shadows it and bounces light), within noise: over
  // all points (the sun's exact 318 dominates), and over the four under the box (sky and the
  // light the box's bottom bounces back, sampled: about 1% noise each at 1024 samples).
  double sumA = 0.0, sumB = 0.0, shadeA = 0.0, shadeB = 0.0;
  int shadowed = 0;
  forFloorPoints([&](float x, float z) {
    const glm::vec3 va = *floorAt(plain, a, x, z), vb = *floorAt(unlit, b, x, z);
    sumA += va.g, sumB += vb.g;
    if (vb.g < 50.0f) {  // under the box: sky and bounces only, no sun (318)
      ++shadowed;
      shadeA += va.g, shadeB += vb.g;
    }
  });
  EXPECT_NEAR(sumB / sumA, 1.0, 0.002);
  EXPECT_EQ(shadowed, 4);
  EXPECT_NEAR(shadeB / shadeA, 1.0, 0.05);

  // Exported: the box's primitive has no TEXCOORD_1, its material no light map.
  const fs::path dir = tempDir("object_flags");
  Baked baked = bakeScene(unlit, 4.0f, directOnly());
  const PostStats post = cleanLightmaps(unlit, baked.atlas, baked.result);
  BakeOutputOptions out;
  out.folder = dir;
  out.sceneName = "unlit";
  writeOutputs(unlit, encodeBakeOutputs(unlit, baked.atlas,
                                        measureAtlas(unlit, baked.atlas, PackOptions{}.padding),
                                        baked.result, &post, out, {}));
  const Scene back = loadScene(dir / "unlit.glb");
  for (const Material& m : back.materials)
    EXPECT_EQ(m.lightmapTexture.image >= 0, m.name != "box") << m.name;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// contributeGI false: light bounces off the box as off a black box, to the byte; it still casts
// its shadow.
TEST(ObjectFlags, ContributeGIFalseBouncesNothing) {
  GltfBuilder noGI = floorAndBox(true, {{"contributeGI", false}});
  GltfBuilder black = floorAndBox(true);
  black.json()["materials"][1]["pbrMetallicRoughness"] = {
      {"baseColorFactor", {0.0, 0.0, 0.0, 1.0}}};
  GltfBuilder white = floorAndBox(true);
  white.json()["materials"][1]["pbrMetallicRoughness"] = {
      {"baseColorFactor", {1.0, 1.0, 1.0, 1.0}}};
  const Scene a = loadBuilt(noGI), b = loadBuilt(black), c = loadBuilt(white);
  BakeOptions o;
  o.samples = 64;
  o.bounces = 3;
  o.skyRadiance = glm::vec3(0.2f);
  const Baked ba = bakeScene(a, 4.0f, o), bb = bakeScene(b, 4.0f, o), bc = bakeScene(c, 4.0f, o);
  double differs = 0.0;
  forFloorPoints([&](float x, float z) {
    const glm::vec3 va = *floorAt(a, ba, x, z), vb = *floorAt(b, bb, x, z),
                    vc = *floorAt(c, bc, x, z);
    EXPECT_NEAR(va.g, vb.g, 1e-5f * std::max(1.0f, vb.g)) << x << ", " << z;
    differs = std::max(differs, static_cast<double>(vc.g - vb.g));
  });
  EXPECT_GT(differs, 0.5) << "a white box's bounce light shows on the floor";
}

TEST(ObjectFlags, InheritedFromNodesAndMeshes) {
  GltfBuilder b;
  MeshData quad = makeQuad();
  const int plain = b.addMesh({quad}, "plain");
  const int noShadow = b.addMesh({quad}, "noShadow");
  b.json()["meshes"][noShadow]["extras"]["lightbake"] = {{"castShadows", false}};
  const int child = b.addNode({{"name", "child"}, {"mesh", plain}});
  const int meshFlagged = b.addNode({{"name", "meshFlagged"}, {"mesh", noShadow}});
  b.addNode({{"name", "parent"},
             {"children", {child}},
             {"extras", {{"lightbake", {{"receiveLightmap", false}, {"lightmapScale", 2.0}}}}}});
  b.setSceneRoots({2, meshFlagged});
  const Scene scene = loadBuilt(b);
  ASSERT_EQ(scene.instances.size(), 2u);
  for (const PrimitiveInstance& i : scene.instances) {
    if (i.name == "child") {
      EXPECT_FALSE(i.receiveLightmap);
      EXPECT_TRUE(i.castShadows);
      EXPECT_FLOAT_EQ(i.texelScale, 2.0f);  // lightmapScale: texelScale's alias
    } else {
      EXPECT_TRUE(i.receiveLightmap);
      EXPECT_FALSE(i.castShadows);
    }
    EXPECT_TRUE(i.contributeGI);
    EXPECT_FALSE(i.excluded);
  }
}

TEST(ObjectFlags, ExcludeAndBadFlags) {
  GltfBuilder b = floorAndBox(true);
  const fs::path dir = tempDir("object_flags_load");
  b.writeGltf(dir / "scene.gltf");
  LoadOptions options;
  options.exclude = {"box"};
  const Scene scene = loadScene(dir / "scene.gltf", options);
  EXPECT_TRUE(scene.instances[1].excluded);
  EXPECT_FALSE(scene.instances[1].castShadows || scene.instances[1].receiveLightmap ||
               scene.instances[1].contributeGI);
  EXPECT_FALSE(scene.instances[0].excluded);
  options.exclude = {"nothing"};
  EXPECT_THROW(
      {
        try {
          loadScene(dir / "scene.gltf", options);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("--exclude nothing"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  auto refused = [&](const json& extras, const char* says) {
    GltfBuilder bad = floorAndBox(true, extras);
    bad.writeGltf(dir / "bad.gltf");
    try {
      loadScene(dir / "bad.gltf");
      ADD_FAILURE() << "loaded " << extras.dump();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  refused({{"castShadows", "no"}}, "extras.lightbake.castShadows must be true or false");
  refused({{"texelScale", 2.0}, {"lightmapScale", 2.0}}, "give one");
  refused({{"lightmapScale", -1.0}}, "lightmapScale must be positive");
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace lightbake::test

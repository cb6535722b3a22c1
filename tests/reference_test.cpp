// The reference path tracer against closed forms (a plane under a uniform sky, a point light's
// inverse-square law, a closed glowing box whose bounces sum a geometric series), against a
// bake of the same scene, and `compare`'s measures on images whose answers are known.
#include <gtest/gtest.h>

#include <cmath>

#include <lightbake/bake.h>
#include <lightbake/compare.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/render.h>
#include <lightbake/unwrap.h>

#include "core/image.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The node rotation that turns a camera's -Z onto -Y (looking straight down).
const json kLookDown = {-0.70710678, 0.0, 0.0, 0.70710678};

void addCamera(GltfBuilder& b, glm::vec3 at, const json& rotation, double yfov = 0.8) {
  json& cameras = b.json()["cameras"];
  cameras.push_back({{"name", "camera"},
                     {"type", "perspective"},
                     {"perspective", {{"yfov", yfov}, {"znear", 0.01}, {"zfar", 100.0}}}});
  b.addNode({{"name", "camera"},
             {"camera", cameras.size() - 1},
             {"translation", {at.x, at.y, at.z}},
             {"rotation", rotation}});
}

json greyMaterial(float albedo) {
  return {{"pbrMetallicRoughness", {{"baseColorFactor", {albedo, albedo, albedo, 1.0}}}}};
}

RenderOptions smallView(int width, int height) {
  RenderOptions options;
  options.width = width;
  options.height = height;
  return options;
}

glm::dvec3 meanOf(const std::vector<glm::vec3>& values) {
  glm::dvec3 sum(0.0);
  for (const glm::vec3& v : values) sum += glm::dvec3(v);
  return sum / static_cast<double>(values.size());
}

class Reference : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = tempDir("reference_test"); }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }
  // Bakes `scene` with `lighting`, cleans it, writes the outputs into `folder` under the test's
  // folder and reads the baked .glb (`name`.glb) back: the file `render` draws.
  Scene bakedFile(const Scene& scene, const Atlas& atlas, const BakeOptions& lighting,
                  const std::string& folder, const std::string& name) {
    BakeResult baked = bake(scene, atlas, lighting);
    const PostStats post = cleanLightmaps(scene, atlas, baked);
    BakeOutputOptions outputOptions;
    outputOptions.folder = dir_ / folder;
    const AtlasStats stats = measureAtlas(scene, atlas, PackOptions{}.padding);
    writeOutputs(scene, encodeBakeOutputs(scene, atlas, stats, baked, &post, outputOptions, {}));
    return loadScene(dir_ / folder / (name + ".glb"));
  }
  fs::path dir_;
};

TEST_F(Reference, PlaneUnderUniformSkyShowsAlbedoTimesSky) {
  // Nothing above the plane: every path escapes to the sky, so E/pi = L with no variance and
  // each pixel is a L to float rounding.
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(20.0f, b.addMaterial(greyMaterial(0.5f)))})}});
  addCamera(b, {0.0f, 1.0f, 0.0f}, kLookDown);
  ReferenceOptions reference;
  reference.samples = 4;
  reference.lighting.skyRadiance = glm::vec3(2.0f, 1.0f, 0.5f);
  const RenderResult image = renderReference(loadBuilt(b), smallView(16, 12), reference);
  ASSERT_EQ(image.linear.size(), 16u * 12u);
  for (std::size_t i = 0; i < image.linear.size(); ++i) {
    EXPECT_NEAR(image.linear[i].r, 1.0f, 1e-5f) << i;
    EXPECT_NEAR(image.linear[i].g, 0.5f, 1e-5f) << i;
    EXPECT_NEAR(image.linear[i].b, 0.25f, 1e-5f) << i;
    EXPECT_EQ(image.coverage[i], 1.0f);
  }
  // The display value is the tone curve of the linear one (a flat image: no averaging).
  const glm::vec3 shown = toneMapAces(glm::vec3(1.0f, 0.5f, 0.25f));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(image.display[0][c], shown[c], 1e-5f);
}

TEST_F(Reference, PointLightFollowsTheInverseSquareLawWhereTheCameraLooks) {
  // A point light of I cd at height h above a plane of albedo a, no sky, no bounces to speak
  // of (nothing to bounce off): radiance a I cos^3(theta) / (pi h^2) at horizontal distance
  // r = h tan(theta), exactly (one exact shadow ray per camera ray).
  constexpr float kIntensity = 20.0f, kHeight = 2.0f, kAlbedo = 0.8f;
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(20.0f, b.addMaterial(greyMaterial(kAlbedo)))})}});
  addLight(b, {{"type", "point"}, {"intensity", kIntensity}},
           {{"translation", {0.0, kHeight, 0.0}}});
  addCamera(b, {0.0f, 3.0f, 0.0f}, kLookDown);
  const Scene scene = loadBuilt(b);
  ReferenceOptions reference;
  reference.samples = 16;
  const RenderResult image = renderReference(scene, smallView(64, 64), reference);
  for (const glm::vec2 at : {glm::vec2(0.0f), glm::vec2(0.5f, 0.0f), glm::vec2(0.3f, -0.6f)}) {
    const glm::vec3 world(at.x, 0.0f, at.y);
    const glm::vec3 p = projectToImage(image.camera, image.width, image.height, world);
    const int x = static_cast<int>(p.x), y = static_cast<int>(p.y);
    // The pixel's centre, where its footprint's mean nearly is (the law is smooth there).
    const glm::vec3 centre = world + glm::vec3((x + 0.5f - p.x), 0.0f, (y + 0.5f - p.y)) *
                                         (2.0f * 3.0f * std::tan(0.4f) / 64.0f);
    const float r2 = centre.x * centre.x + centre.z * centre.z;
    const float d2 = r2 + kHeight * kHeight, cosine = kHeight / std::sqrt(d2);
    const float expected = kAlbedo * kIntensity * cosine / (static_cast<float>(kPi) * d2);
    const glm::vec3 seen = image.linear[static_cast<std::size_t>(y) * 64 + x];
    EXPECT_NEAR(seen.g, expected, 0.002f * expected) << at.x << ", " << at.y;
    EXPECT_EQ(seen.r, seen.g);
  }
}

// A closed box seen from inside: every wall of albedo a emits Le (single-sided, facing in), so
// E/pi is Le from the walls straight, plus a^k Le after k bounces: with B bounces a wall shows
// Le (1 + a + ... + a^(B+1)).
GltfBuilder glowingBox(float albedo) {
  GltfBuilder b;
  json material = greyMaterial(albedo);
  material["emissiveFactor"] = {1.0, 1.0, 1.0};
  MeshData box = makeCube(1.0f, glm::vec3(0.0f), b.addMaterial(material));
  for (std::size_t k = 0; k < box.indices.size(); k += 3)
    std::swap(box.indices[k + 1], box.indices[k + 2]);
  for (glm::vec3& n : box.normals) n = -n;
  b.addNode({{"mesh", b.addMesh({box})}});
  addCamera(b, {0.0f, 0.0f, 0.5f}, json::array({0.0, 0.0, 0.0, 1.0}), 1.2);
  return b;
}

TEST_F(Reference, ClosedGlowingBoxSumsOneGeometricTermPerBounce) {
  constexpr float kAlbedo = 0.5f;
  const Scene scene = loadBuilt(glowingBox(kAlbedo));
  for (const int bounces : {0, 1, 3}) {
    ReferenceOptions reference;
    reference.samples = 16;
    reference.lighting.bounces = bounces;
    const RenderResult image = renderReference(scene, smallView(24, 24), reference);
    double expected = 0.0;
    for (int k = 0; k <= bounces + 1; ++k) expected += std::pow(kAlbedo, k);
    // 9216 paths: the mean's noise (MIS, Russian roulette) is about 0.1%.
    const glm::dvec3 mean = meanOf(image.linear);
    EXPECT_NEAR(mean.g, expected, 0.005 * expected) << bounces << " bounces";
  }
}

TEST_F(Reference, BlendCompositesAndSingleSidedBackFacesAreCulledAsInRender) {
  // Black surfaces that only emit, so that nothing lights anything: a plane emitting white; in
  // front of it a BLEND quad of alpha 0.25 emitting red (0.25 red over 0.75 white), and a
  // single-sided quad turned away from the camera emitting blue, which the camera must not see.
  GltfBuilder b;
  auto emitting = [&](glm::vec3 e, float alpha, bool blend) {
    json m = {{"pbrMetallicRoughness", {{"baseColorFactor", {0.0, 0.0, 0.0, alpha}}}},
              {"emissiveFactor", {e.x, e.y, e.z}}};
    if (blend) m["alphaMode"] = "BLEND";
    return b.addMaterial(m);
  };
  b.addNode({{"mesh", b.addMesh({makeQuad(20.0f, emitting(glm::vec3(1.0f), 1.0f, false))})}});
  b.addNode({{"mesh", b.addMesh({makeQuad(0.5f, emitting({1, 0, 0}, 0.25f, true))})},
             {"translation", {-0.5, 1.0, 0.0}}});
  MeshData away = makeQuad(0.5f, emitting({0, 0, 1}, 1.0f, false));
  for (std::size_t k = 0; k < away.indices.size(); k += 3)
    std::swap(away.indices[k + 1], away.indices[k + 2]);
  b.addNode({{"mesh", b.addMesh({away})}, {"translation", {0.5, 1.0, 0.0}}});
  addCamera(b, {0.0f, 3.0f, 0.0f}, kLookDown);
  ReferenceOptions reference;
  reference.samples = 4;
  const Scene scene = loadBuilt(b);
  // render() without light maps shows albedo + emission: here the same values.
  for (const RenderResult& image :
       {renderReference(scene, smallView(64, 64), reference), render(scene, smallView(64, 64))}) {
    auto seen = [&](glm::vec3 world) {
      const glm::vec3 p = projectToImage(image.camera, image.width, image.height, world);
      return image.linear[static_cast<std::size_t>(p.y) * 64 + static_cast<std::size_t>(p.x)];
    };
    const glm::vec3 blended = seen({-0.5f, 1.0f, 0.0f});
    EXPECT_NEAR(blended.r, 1.0f, 1e-5f);
    EXPECT_NEAR(blended.g, 0.75f, 1e-5f);
    EXPECT_NEAR(blended.b, 0.75f, 1e-5f);
    EXPECT_EQ(seen({0.5f, 1.0f, 0.0f}), glm::vec3(1.0f));
  }
}

TEST_F(Reference, SameBytesForAnyThreadCount) {
  const Scene scene = loadBuilt(glowingBox(0.7f));
  ReferenceOptions reference;
  reference.samples = 8;
  RenderOptions options = smallView(20, 16);
  options.threads = 1;
  const RenderResult one = renderReference(scene, options, reference);
  options.threads = 2;
  const RenderResult two = renderReference(scene, options, reference);
  EXPECT_EQ(one.linear, two.linear);
  EXPECT_EQ(one.display, two.display);
  reference.lighting.seed = 7;
  EXPECT_NE(renderReference(scene, options, reference).linear, one.linear) << "seed unused";
}

TEST_F(Reference, BadOptionsAreRefused) {
  const Scene scene = loadBuilt(glowingBox(0.5f));
  ReferenceOptions reference;
  RenderOptions options = smallView(8, 8);
  options.view = RenderView::Albedo;
  EXPECT_THROW(renderReference(scene, options, reference), OptionsError);
  options.view = RenderView::Lit;
  reference.samples = 0;
  EXPECT_THROW(renderReference(scene, options, reference), OptionsError);
  reference.samples = 4;
  reference.lighting.bounces = -2;
  EXPECT_THROW(renderReference(scene, options, reference), OptionsError);
}

TEST_F(Reference, LightmapRenderOfABakeMatchesTheReference) {
  // A box on a floor, a point light with a radius and a sky: the light-map render of a modest
  // bake against the path-traced view. The bound is loose (a small bake, a noisy reference);
  // the bench (bench/reference_vs_bake.py) measures the converged case.
  GltfBuilder b;
  const int grey = b.addMaterial(greyMaterial(0.6f));
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f, grey)})}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.4f, glm::vec3(0.2f, 0.4f, -0.2f), grey)})}});
  addLight(b,
           {{"type", "point"}, {"intensity", 6.0}, {"extras", {{"lightbake", {{"radius", 0.1}}}}}},
           {{"translation", {1.0, 2.0, 1.0}}});
  // Looking down at the floor at 45 degrees from (0, 2.5, 2.5).
  addCamera(b, {0.0f, 2.5f, 2.5f}, json::array({-0.38268343, 0.0, 0.0, 0.92387953}));
  b.writeGltf(dir_ / "scene.gltf");
  const Scene scene = loadScene(dir_ / "scene.gltf");
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 16.0f;
  const Atlas atlas = pack(scene, unwrap(scene, unwrapOptions));
  BakeOptions lighting;
  lighting.samples = 64;
  lighting.skyRadiance = glm::vec3(0.3f);
  const Scene bakedScene = bakedFile(scene, atlas, lighting, "baked", "scene");

  const RenderOptions view = smallView(48, 36);
  ComparedImage lightmap, truth;
  lightmap.width = truth.width = view.width;
  lightmap.height = truth.height = view.height;
  lightmap.channels = truth.channels = 3;
  lightmap.rgb = render(bakedScene, view).linear;
  ReferenceOptions reference;
  reference.samples = 64;
  reference.lighting = lighting;
  truth.rgb = renderReference(bakedScene, view, reference).linear;
  writeBytes(dir_ / "lightmap.exr", encodeExrHalf(view.width, view.height, lightmap.rgb));
  writeBytes(dir_ / "reference.exr", encodeExrHalf(view.width, view.height, truth.rgb));
  const CompareResult r = compareImages(lightmap, truth);
  EXPECT_LT(r.relativeRmse, 0.06);  // 0.022 measured
  EXPECT_NEAR(r.meanRatio, 1.0, 0.05);
  // And a light map that is wrong by a fifth is told apart.
  ComparedImage wrong = lightmap;
  for (glm::vec3& v : wrong.rgb) v *= 1.2f;
  EXPECT_GT(compareImages(wrong, truth).relativeRmse, 0.15);
}

// A closed room modelled facing out with a double-sided material, seen from inside: with the
// default DoubleSided::Auto its walls are baked for the side the camera sees and the light-map
// render matches the path-traced view; DoubleSided::Front bakes the outside, which sees nothing.
TEST_F(Reference, RoomModelledFacingOutMatchesTheReferenceByDefault) {
  GltfBuilder b;
  json material = greyMaterial(0.7f);
  material["doubleSided"] = true;
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f), b.addMaterial(material))})}});
  addLight(b,
           {{"type", "point"}, {"intensity", 4.0}, {"extras", {{"lightbake", {{"radius", 0.1}}}}}},
           {{"translation", {0.3, 0.5, -0.2}}});
  addCamera(b, {0.0f, 0.0f, 0.9f}, json::array({0.0, 0.0, 0.0, 1.0}), 1.2);
  b.writeGltf(dir_ / "room.gltf");
  const Scene scene = loadScene(dir_ / "room.gltf");
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 16.0f;
  const Atlas atlas = pack(scene, unwrap(scene, unwrapOptions));
  const RenderOptions view = smallView(40, 30);
  BakeOptions lighting;
  lighting.samples = 64;
  ReferenceOptions reference;
  reference.samples = 256;  // every light here but the point light is sampled: noisy at 64
  reference.lighting = lighting;
  ComparedImage truth;
  truth.width = view.width;
  truth.height = view.height;
  truth.channels = 3;
  truth.rgb = renderReference(scene, view, reference).linear;
  auto lightmapView = [&](DoubleSided side) {
    BakeOptions options = lighting;
    options.doubleSided = side;
    ComparedImage image = truth;
    image.rgb = render(bakedFile(scene, atlas, options,
                                 side == DoubleSided::Auto ? "auto" : "front", "room"),
                       view)
                    .linear;
    return image;
  };
  const CompareResult automatic = compareImages(lightmapView(DoubleSided::Auto), truth);
  std::cout << "[ measured ] room facing out, double-sided: relative RMSE "
            << automatic.relativeRmse << ", mean ratio " << automatic.meanRatio << "\n";
  EXPECT_LT(automatic.relativeRmse, 0.08);
  EXPECT_NEAR(automatic.meanRatio, 1.0, 0.05);
  EXPECT_LT(compareImages(lightmapView(DoubleSided::Front), truth).meanRatio, 0.1);
}

// A panel (single-sided, facing down) hung 5 cm below the ceiling of a closed room lit by a
// point light; a camera in the gap looks up at the ceiling above the panel, 15 cm in from its
// edge. That ceiling sees the
// panel's back in nearly every direction, yet it is not inside anything: its light map keeps the
// little light that reaches it through the gap, where a refill would copy the lit ceiling in
// (66 times the reference, measured with the open-gap probe off). The light-map render against
// the path-traced view, point by point; the bound leaves room for the light map's texels (5 cm)
// across the light's steep rise towards the panel's edge and for both estimates' noise (1.2
// measured).
TEST_F(Reference, CeilingInAGapAboveAPanelMatchesTheReference) {
  GltfBuilder b;
  const int grey = b.addMaterial(greyMaterial(0.7f));
  MeshData room = makeCube(1.0f, glm::vec3(0.0f, 1.0f, 0.0f), grey);  // y from 0 to 2
  for (std::size_t i = 0; i < room.indices.size(); i += 3)
    std::swap(room.indices[i + 1], room.indices[i + 2]);  // facing in
  for (glm::vec3& n : room.normals) n = -n;
  b.addNode({{"mesh", b.addMesh({room})}});
  MeshData panel = makeQuad(1.0f, grey);  // 1 m square in the XZ plane, facing +Y
  for (std::size_t i = 0; i < panel.indices.size(); i += 3)
    std::swap(panel.indices[i + 1], panel.indices[i + 2]);  // facing down
  for (glm::vec3& n : panel.normals) n = -n;
  for (glm::vec3& p : panel.positions) p.y = 1.95f;
  b.addNode({{"mesh", b.addMesh({panel})}});
  addLight(b, {{"type", "point"}, {"intensity", 8.0}}, {{"translation", {0.6, 1.0, 0.6}}});
  // In the gap, 2.5 cm under the ceiling, looking straight up (-Z turned onto +Y).
  addCamera(b, {0.35f, 1.975f, 0.0f}, json::array({0.70710678, 0.0, 0.0, 0.70710678}), 1.0);
  b.json()["cameras"][0]["perspective"]["znear"] = 0.001;
  b.writeGltf(dir_ / "gap.gltf");
  const Scene scene = loadScene(dir_ / "gap.gltf");
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 20.0f;
  const Atlas atlas = pack(scene, unwrap(scene, unwrapOptions));
  BakeOptions lighting;
  lighting.samples = 512;
  const Scene bakedScene = bakedFile(scene, atlas, lighting, "baked", "gap");
  const RenderOptions view = smallView(16, 16);
  ComparedImage lightmap, truth;
  lightmap.width = truth.width = view.width;
  lightmap.height = truth.height = view.height;
  lightmap.channels = truth.channels = 3;
  lightmap.rgb = render(bakedScene, view).linear;
  ReferenceOptions reference;
  reference.samples = 1024;
  reference.lighting = lighting;
  truth.rgb = renderReference(scene, view, reference).linear;
  const CompareResult r = compareImages(lightmap, truth);
  std::cout << "[ measured ] ceiling in the gap: light map " << meanOf(lightmap.rgb).g
            << ", reference " << meanOf(truth.rgb).g << ", ratio " << r.meanRatio
            << ", relative RMSE " << r.relativeRmse << "\n";
  EXPECT_NEAR(r.meanRatio, 1.0, 0.4);
}

// ---- compare ---------------------------------------------------------------------------------

ComparedImage uniformImage(int width, int height, glm::vec3 value, std::string path = "a") {
  ComparedImage image;
  image.path = std::move(path);
  image.width = width;
  image.height = height;
  image.channels = 3;
  image.rgb.assign(static_cast<std::size_t>(width) * height, value);
  return image;
}

TEST(Compare, UniformImageAgainstItselfScaled) {
  const ComparedImage b = uniformImage(8, 4, glm::vec3(0.5f), "b");
  const ComparedImage a = uniformImage(8, 4, glm::vec3(0.55f), "a");
  const CompareResult r = compareImages(a, b);
  EXPECT_EQ(r.pixels, 32u);
  EXPECT_EQ(r.counted, 32u);
  EXPECT_NEAR(r.meanRatio, 1.1, 1e-6);
  EXPECT_NEAR(r.relativeRmse, 0.1, 1e-6);
  EXPECT_NEAR(r.pixelRelativeRmse, 0.1, 1e-6);
  // MSE 0.05^2, peak 0.5: 10 log10(0.25 / 0.0025) = 20 dB.
  EXPECT_NEAR(r.psnr, 20.0, 1e-4);
  EXPECT_TRUE(std::isinf(compareImages(b, b).psnr));
  EXPECT_EQ(compareImages(b, b).relativeRmse, 0.0);
}

TEST(Compare, MaskLeavesPixelsOut) {
  // Half the pixels wrong by 100%, the other half right; the mask keeps the right half only.
  ComparedImage b = uniformImage(4, 2, glm::vec3(1.0f), "b");
  ComparedImage a = b;
  ComparedImage mask = uniformImage(4, 2, glm::vec3(1.0f), "mask");
  for (int x = 0; x < 4; ++x) {
    a.rgb[static_cast<std::size_t>(x)] = glm::vec3(2.0f);  // the top row
    mask.rgb[static_cast<std::size_t>(x)] = glm::vec3(0.0f);
  }
  const CompareResult all = compareImages(a, b);
  EXPECT_NEAR(all.relativeRmse, std::sqrt(0.5), 1e-6);  // sqrt(4 x 3 / (8 x 3))
  EXPECT_NEAR(all.meanRatio, 1.5, 1e-6);
  CompareOptions options;
  options.mask = &mask;
  const CompareResult masked = compareImages(a, b, options);
  EXPECT_EQ(masked.counted, 4u);
  EXPECT_EQ(masked.masked, 4u);
  EXPECT_EQ(masked.relativeRmse, 0.0);
  EXPECT_NEAR(masked.meanRatio, 1.0, 1e-9);
  // A NaN is left out and counted.
  a.rgb[7] = glm::vec3(std::nanf(""));
  EXPECT_EQ(compareImages(a, b, options).nonFinite, 1u);
}

TEST(Compare, DifferentSizesOrChannelsNameBothFiles) {
  const ComparedImage a = uniformImage(4, 4, glm::vec3(1.0f), "first.exr");
  const ComparedImage b = uniformImage(4, 3, glm::vec3(1.0f), "second.exr");
  try {
    compareImages(a, b);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("first.exr (4x4, 3 channels)"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("second.exr (4x3, 3 channels)"), std::string::npos);
  }
  ComparedImage c = uniformImage(4, 4, glm::vec3(1.0f), "rgba.exr");
  c.channels = 4;
  EXPECT_THROW(compareImages(a, c), Error);
  ComparedImage mask = uniformImage(2, 2, glm::vec3(1.0f), "small_mask.png");
  CompareOptions options;
  options.mask = &mask;
  try {
    compareImages(a, a, options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("small_mask.png"), std::string::npos) << e.what();
  }
}

TEST(Compare, ReadsExrAndPngAndNamesBrokenFiles) {
  const fs::path dir = tempDir("compare_read");
  const std::vector<glm::vec3> rgb = {{0.25f, 0.5f, 2.0f}, {0.0f, 1.0f, 4.0f}};
  writeBytes(dir / "a.exr", encodeExrHalf(2, 1, rgb));
  const ComparedImage exr = readComparedImage(dir / "a.exr");
  EXPECT_EQ(exr.width, 2);
  EXPECT_EQ(exr.height, 1);
  EXPECT_EQ(exr.channels, 4);  // encodeExrHalf writes RGBA
  EXPECT_EQ(exr.rgb, rgb);     // all exact in half floats
  writeBytes(dir / "b.png", makePng(2, 1, {255, 0, 188, 255, 0, 0, 0, 255}));
  const ComparedImage png = readComparedImage(dir / "b.png");
  EXPECT_EQ(png.channels, 4);
  EXPECT_EQ(png.rgb[0].r, 1.0f);
  EXPECT_EQ(png.rgb[0].g, 0.0f);
  EXPECT_NEAR(png.rgb[0].b, 0.5029f, 1e-3f);  // sRGB-decoded
  auto messageOf = [](const fs::path& path) {
    try {
      readComparedImage(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(messageOf(dir / "missing.exr").find("missing.exr"), std::string::npos);
  std::vector<std::uint8_t> cut = readBytes(dir / "a.exr");
  cut.resize(cut.size() / 2);
  writeBytes(dir / "cut.exr", cut);
  EXPECT_NE(messageOf(dir / "cut.exr").find("cut.exr"), std::string::npos);
  writeText(dir / "text.png", "not an image");
  EXPECT_NE(messageOf(dir / "text.png").find("text.png"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Compare, HeatMapIsBlackWhereEqualAndHasAColourBar) {
  ComparedImage b = uniformImage(32, 16, glm::vec3(1.0f), "b");
  ComparedImage a = b;
  a.rgb[0] = glm::vec3(2.0f);  // +100%: past the range, yellow
  a.rgb[1] = glm::vec3(0.0f);  // -100%: cyan
  const std::vector<std::uint8_t> png = encodeHeatMapPng(a, b);
  Image decoded;
  std::string why;
  ASSERT_TRUE(decodeImage(png.data(), png.size(), decoded, why)) << why;
  EXPECT_EQ(decoded.width, 32);
  EXPECT_EQ(decoded.height, 16 + 8);
  auto at = [&](int x, int y) {
    const std::uint8_t* p = &decoded.rgba[(static_cast<std::size_t>(y) * 32 + x) * 4];
    return std::array<int, 3>{p[0], p[1], p[2]};
  };
  EXPECT_EQ(at(0, 0), (std::array<int, 3>{255, 255, 0}));
  EXPECT_EQ(at(1, 0), (std::array<int, 3>{0, 255, 255}));
  EXPECT_EQ(at(5, 5), (std::array<int, 3>{0, 0, 0}));
  // The bar: red to yellow at its right end (+range), blue to cyan at its left (-range).
  EXPECT_EQ(at(31, 20)[0], 255);
  EXPECT_GT(at(31, 20)[1], 200);
  EXPECT_EQ(at(0, 20)[2], 255);
  EXPECT_EQ(at(0, 20)[0], 0);
}

}  // namespace
}  // namespace lightbake::test

// The renderer against known answers: a constant light map times an albedo, a texture, the
// depth test, back-face culling, alpha MASK, the automatic camera's framing, the validity and
// chart views, and its errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <lightbake/bake.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/render.h>
#include <lightbake/unwrap.h>

#include "test_scenes.h"

namespace lightbake::test {
namespace {

// Options for the albedo view (no light map needed) of a width x height image.
RenderOptions albedoView(int width, int height) {
  RenderOptions options;
  options.width = width;
  options.height = height;
  options.view = RenderView::Albedo;
  return options;
}

// Pixels covered by geometry, partial coverage counted by its share.
float coveredPixels(const RenderResult& img) {
  float coverage = 0.0f;
  for (float c : img.coverage) coverage += c;
  return coverage;
}

namespace fs = std::filesystem;
using nlohmann::json;

// The node rotation that turns a camera's -Z onto -Y (looking straight down; its up is -Z).
const json kLookDown = {-0.70710678, 0.0, 0.0, 0.70710678};
// ... and onto +Y (looking straight up).
const json kLookUp = {0.70710678, 0.0, 0.0, 0.70710678};

void addCamera(GltfBuilder& b, const std::string& name, glm::vec3 at, const json& rotation,
               double yfov = 0.8) {
  json& cameras = b.json()["cameras"];
  cameras.push_back({{"name", name},
                     {"type", "perspective"},
                     {"perspective", {{"yfov", yfov}, {"znear", 0.01}, {"zfar", 100.0}}}});
  b.addNode({{"name", name},
             {"camera", cameras.size() - 1},
             {"translation", {at.x, at.y, at.z}},
             {"rotation", rotation}});
}

// Light-map UVs from world x and z over a square of side `extent` centred on the origin.
LightmapUVs planarUVs(const Scene& s, float extent) {
  LightmapUVs uvs;
  for (const glm::uvec3& t : s.triangles)
    for (int c = 0; c < 3; ++c) {
      const glm::vec3& p = s.positions[t[c]];
      uvs.cornerUVs.emplace_back(p.x / extent + 0.5f, p.z / extent + 0.5f);
    }
  return uvs;
}

std::string pngDataUri(const std::vector<std::uint8_t>& png) {
  return "data:image/png;base64," + base64Encode(png);
}

class Render : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = tempDir("render_test"); }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }

  // `b` exported with a one-page light map `page` (width x height values, E/pi, as `encoding`
  // PNG) at planar UVs over `extent`, and optionally a validity mask, then loaded back as a
  // baked file.
  Scene baked(const GltfBuilder& b, int width, int height, const std::vector<glm::vec3>& page,
              float extent, const std::vector<std::uint8_t>& validityPng = {},
              PngEncoding encoding = PngEncoding::Linear) {
    b.writeGltf(dir_ / "scene.gltf");
    const Scene scene = loadScene(dir_ / "scene.gltf");
    const LightmapUVs uvs = planarUVs(scene, extent);
    ExportOptions options;
    options.uvs = &uvs;
    options.lightmapEncoding = chooseLightmapEncoding(encoding, {&page});
    options.lightmapIntensity = lightmapIntensity(options.lightmapEncoding);
    options.pagePngs = {encodeLightmapPng(width, height, page, options.lightmapEncoding, 0)};
    if (!validityPng.empty()) options.pageValidityPngs = {validityPng};
    writeGltf(scene, dir_ / "baked.glb", options);
    return loadScene(dir_ / "baked.glb");
  }

  fs::path dir_;
};

std::size_t pixelAt(const RenderResult& image, const glm::vec3& world) {
  const glm::vec3 p = projectToImage(image.camera, image.width, image.height, world);
  const int x = static_cast<int>(std::floor(p.x)), y = static_cast<int>(std::floor(p.y));
  EXPECT_TRUE(x >= 0 && x < image.width && y >= 0 && y < image.height) << x << ", " << y;
  return static_cast<std::size_t>(std::clamp(y, 0, image.height - 1)) * image.width +
         static_cast<std::size_t>(std::clamp(x, 0, image.width - 1));
}

TEST_F(Render, ConstantLightmapTimesAlbedo) {
  GltfBuilder b = makeQuadScene();
  const glm::vec3 albedo(0.5f, 0.25f, 0.8f);
  setMaterialEverywhere(
      b, {{"pbrMetallicRoughness", {{"baseColorFactor", {albedo.r, albedo.g, albedo.b, 1.0}}}}});
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  // Thirds of the largest value are exact in 8 bits (85 and 170 of 255).
  const glm::vec3 light(0.6f, 0.3f, 0.9f);
  const Scene scene = baked(b, 4, 4, std::vector<glm::vec3>(16, light), 1.0f);
  ASSERT_GE(scene.materials[0].lightmapTexture.image, 0);
  EXPECT_NEAR(scene.materials[0].lightmapIntensity, 0.9 * kPi, 1e-5);
  EXPECT_EQ(scene.materials[0].lightmapEncoding.encoding, PngEncoding::Linear);

  RenderOptions options;
  options.width = 64;
  options.height = 48;
  const RenderResult image = render(scene, options);
  EXPECT_NE(image.cameraDescription.find("\"top\""), std::string::npos) << image.cameraDescription;
  EXPECT_TRUE(image.warnings.empty());
  std::size_t covered = 0;
  for (std::size_t i = 0; i < image.linear.size(); ++i) {
    if (image.coverage[i] < 1.0f) {
      EXPECT_TRUE(image.coverage[i] > 0.0f || image.linear[i] == glm::vec3(0.0f));
      continue;
    }
    ++covered;
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(image.linear[i][c], albedo[c] * light[c], 1e-5) << i;
  }
  // The 1 m quad seen from 1.5 m with a 0.8 rad field of view: about half the image height.
  EXPECT_GT(covered, 400u);
  EXPECT_EQ(image.coverage[pixelAt(image, glm::vec3(0.0f))], 1.0f);
  EXPECT_EQ(image.coverage[0], 0.0f);  // the corner sees past the quad

  // The display values are the tone curve of the same radiance.
  const glm::vec3 shown = image.display[pixelAt(image, glm::vec3(0.0f))];
  const glm::vec3 expected = toneMapAces(albedo * light);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(shown[c], expected[c], 1e-5);

  // Auto exposure brings the one luminance there is to mid grey.
  options.autoExposure = true;
  const RenderResult exposed = render(scene, options);
  const float luminance = glm::dot(albedo * light, glm::vec3(0.2126f, 0.7152f, 0.0722f));
  EXPECT_NEAR(exposed.exposure, std::log2(0.18f / luminance), 1e-4);
  EXPECT_EQ(exposed.linear, image.linear);
}

// Known answers: three.js r187's ACESFilmicToneMapping and NeutralToneMapping
// (tonemapping_pars_fragment.glsl.js) evaluated in double precision, independently of the C++.
TEST(ToneCurves, AreThreeJsCurves) {
  struct Case {
    glm::vec3 in, aces, neutral;
  };
  const Case cases[] = {
      {{0.18f, 0.18f, 0.18f}, {0.213105f, 0.213105f, 0.213103f}, {0.14f, 0.14f, 0.14f}},
      {{1.0f, 0.5f, 0.25f}, {0.789263f, 0.569175f, 0.364231f}, {0.869091f, 0.422529f, 0.199248f}},
      {{4.0f, 2.0f, 0.1f}, {0.983514f, 0.893190f, 0.504384f}, {0.983256f, 0.639951f, 0.313812f}},
      {{0.05f, 0.02f, 0.01f}, {0.027060f, 0.007393f, 0.003022f}, {0.040625f, 0.010625f, 0.000625f}},
  };
  for (const Case& c : cases)
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(toneMap(c.in, ToneCurve::Aces)[k], c.aces[k], 2e-5)
          << c.in[0] << " channel " << k;
      EXPECT_NEAR(toneMap(c.in, ToneCurve::Neutral)[k], c.neutral[k], 2e-5)
          << c.in[0] << " channel " << k;
    }
  EXPECT_EQ(toneMapAces(glm::vec3(0.0f)), glm::vec3(0.0f));
  EXPECT_EQ(toneMapAces(glm::vec3(1e6f)), glm::vec3(1.0f));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(toneMapNeutral(glm::vec3(1e6f))[k], 1.0f, 1e-6);
  ToneCurve parsed = ToneCurve::Aces;
  EXPECT_TRUE(parseToneCurve("neutral", parsed));
  EXPECT_EQ(parsed, ToneCurve::Neutral);
  EXPECT_FALSE(parseToneCurve("filmic", parsed));
  EXPECT_STREQ(toneCurveName(ToneCurve::Aces), "aces");
}

TEST_F(Render, NeutralToneCurveShowsTheSameRadiance) {
  GltfBuilder b = makeQuadScene();
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  const glm::vec3 light(0.6f, 0.3f, 0.9f);
  const Scene scene =
      baked(b, 4, 4, std::vector<glm::vec3>(16, light), 1.0f, {}, PngEncoding::Rgbm);
  RenderOptions options;
  options.width = 32;
  options.height = 24;
  options.exposure = 1.0f;
  options.tone = ToneCurve::Neutral;
  const RenderResult image = render(scene, options);
  const std::size_t centre = pixelAt(image, glm::vec3(0.0f));
  const glm::vec3 expected = toneMapNeutral(image.linear[centre] * 2.0f);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(image.display[centre][c], expected[c], 1e-5);
}

TEST_F(Render, EveryPngEncodingDecodesToTheSameLight) {
  GltfBuilder b = makeQuadScene();
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  const glm::vec3 light(0.6f, 0.3f, 0.9f);
  for (PngEncoding encoding : {PngEncoding::Linear, PngEncoding::Srgb, PngEncoding::Rgbm}) {
    const Scene scene = baked(b, 4, 4, std::vector<glm::vec3>(16, light), 1.0f, {}, encoding);
    ASSERT_EQ(scene.materials[0].lightmapEncoding.encoding, encoding);
    RenderOptions options;
    options.width = 32;
    options.height = 32;
    options.view = RenderView::Lightmap;
    const RenderResult image = render(scene, options);
    const glm::vec3 got = image.linear[pixelAt(image, glm::vec3(0.0f))];
    // Within a code or so of 8 bits (dithered for linear and srgb).
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], light[c], 0.01f) << pngEncodingName(encoding);
  }
}

TEST_F(Render, LightmapViewAndEmission) {
  GltfBuilder b = makeQuadScene();
  setMaterialEverywhere(b, {{"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.5, 0.5, 1.0}}}},
                            {"emissiveFactor", {0.25, 0.0, 0.0}}});
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  const glm::vec3 light(0.6f, 0.3f, 0.9f);
  const Scene scene = baked(b, 4, 4, std::vector<glm::vec3>(16, light), 1.0f);
  RenderOptions options;
  options.width = 32;
  options.height = 32;
  const std::size_t centre = pixelAt(render(scene, options), glm::vec3(0.0f));
  const RenderResult lit = render(scene, options);
  EXPECT_NEAR(lit.linear[centre].r, 0.5f * 0.6f + 0.25f, 1e-5);
  EXPECT_NEAR(lit.linear[centre].g, 0.5f * 0.3f, 1e-5);
  options.view = RenderView::Lightmap;
  const RenderResult alone = render(scene, options);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(alone.linear[centre][c], light[c], 1e-5);
}

TEST_F(Render, TexturedQuadShowsItsTexture) {
  // 4 x 4 texels in 2 x 2 blocks: red, green / blue, white.
  std::vector<std::uint8_t> rgba;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) {
      const int block = (y / 2) * 2 + x / 2;
      const std::uint8_t colours[4][4] = {
          {255, 0, 0, 255}, {0, 255, 0, 255}, {0, 0, 255, 255}, {255, 255, 255, 255}};
      rgba.insert(rgba.end(), colours[block], colours[block] + 4);
    }
  GltfBuilder b = makeQuadScene();
  const int image = b.addImage({{"uri", pngDataUri(makePng(4, 4, rgba))}});
  const int texture = b.addTexture({{"source", image}});
  setMaterialEverywhere(b,
                        {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  const Scene scene = loadBuilt(b);
  RenderOptions options = albedoView(64, 64);
  const RenderResult img = render(scene, options);
  // makeQuad's TEXCOORD_0 is (x + 0.5, z + 0.5): the block centres at u, v = 0.25, 0.75.
  struct Probe {
    glm::vec3 world, colour;
  };
  const Probe probes[] = {{{-0.25f, 0.0f, -0.25f}, {1, 0, 0}},
                          {{0.25f, 0.0f, -0.25f}, {0, 1, 0}},
                          {{-0.25f, 0.0f, 0.25f}, {0, 0, 1}},
                          {{0.25f, 0.0f, 0.25f}, {1, 1, 1}}};
  for (const Probe& probe : probes) {
    const glm::vec3 got = img.linear[pixelAt(img, probe.world)];
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(got[c], probe.colour[c], 1e-3) << probe.world.x << " " << probe.world.z;
  }
}

TEST_F(Render, MinifiedTextureReadsFromMipLevels) {
  // A black and white checker of single texels, 256 x 256 on a quad that covers about 50
  // samples across: five texels a sample. Mip levels average it to grey (0.5 in linear light);
  // the full-size level alone would alias to black or white.
  const int n = 256;
  std::vector<std::uint8_t> rgba;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const std::uint8_t v = (x + y) % 2 ? 255 : 0;
      rgba.insert(rgba.end(), {v, v, v, 255});
    }
  GltfBuilder b = makeQuadScene();
  const int image = b.addImage({{"uri", pngDataUri(makePng(n, n, rgba))}});
  const int texture = b.addTexture({{"source", image}});
  setMaterialEverywhere(b,
                        {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  // Heights at which the samples fall at every phase of the texel grid.
  for (const float height : {2.7f, 3.1f, 3.7f}) {
    GltfBuilder seen = b;
    addCamera(seen, "top", {0.0f, height, 0.0f}, kLookDown);
    RenderOptions options = albedoView(64, 64);
    const RenderResult img = render(loadBuilt(seen), options);
    std::size_t covered = 0;
    float worst = 0.0f;
    for (std::size_t i = 0; i < img.linear.size(); ++i) {
      if (img.coverage[i] < 1.0f) continue;
      ++covered;
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(img.linear[i][c] - 0.5f));
    }
    EXPECT_GT(covered, 200u) << height;
    EXPECT_LT(worst, 0.02f) << height;
  }
}

// Two quads seen from above: a small red one 0.5 m above a large green one.
GltfBuilder nearAndFarQuads(bool nearFirst) {
  GltfBuilder b;
  const int red = b.addMaterial({{"pbrMetallicRoughness", {{"baseColorFactor", {1, 0, 0, 1}}}}});
  const int green = b.addMaterial({{"pbrMetallicRoughness", {{"baseColorFactor", {0, 1, 0, 1}}}}});
  const int nearMesh = b.addMesh({makeQuad(0.5f, red)});
  const int farMesh = b.addMesh({makeQuad(2.0f, green)});
  const json nearNode = {{"mesh", nearMesh}, {"translation", {0.0, 0.5, 0.0}}};
  const json farNode = {{"mesh", farMesh}};
  b.addNode(nearFirst ? nearNode : farNode);
  b.addNode(nearFirst ? farNode : nearNode);
  addCamera(b, "top", {0.0f, 2.0f, 0.0f}, kLookDown);
  return b;
}

TEST_F(Render, NearQuadHidesFarQuadInEitherOrder) {
  for (bool nearFirst : {true, false}) {
    const Scene scene = loadBuilt(nearAndFarQuads(nearFirst));
    RenderOptions options = albedoView(64, 64);
    const RenderResult img = render(scene, options);
    EXPECT_EQ(img.linear[pixelAt(img, {0.0f, 0.5f, 0.0f})], glm::vec3(1, 0, 0)) << nearFirst;
    EXPECT_EQ(img.linear[pixelAt(img, {0.8f, 0.0f, 0.8f})], glm::vec3(0, 1, 0)) << nearFirst;
  }
}

TEST_F(Render, TrianglesCrossingTheNearPlaneAreClipped) {
  // A camera 1 m above a 200 m floor that runs far behind it, looking along -Z: the floor fills
  // the image below the horizon and nothing above it.
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(200.0f)})}});
  addCamera(b, "level", {0.0f, 1.0f, 0.0f}, json::array({0.0, 0.0, 0.0, 1.0}));
  const Scene scene = loadBuilt(b);
  RenderOptions options = albedoView(64, 48);
  const RenderResult img = render(scene, options);
  for (int y = 0; y < options.height; ++y)
    for (int x = 0; x < options.width; ++x) {
      const float c = img.coverage[static_cast<std::size_t>(y) * options.width + x];
      // The floor's far edge, 100 m away, is 0.6 px below the horizon.
      if (y < options.height / 2) {
        EXPECT_EQ(c, 0.0f) << x << ", " << y;
      }
      if (y > options.height / 2) {
        EXPECT_EQ(c, 1.0f) << x << ", " << y;
      }
    }
}

TEST_F(Render, OrthographicCamera) {
  // Half-height 1 m: the 1 m quad covers the middle half of a square image, exactly.
  GltfBuilder b = makeQuadScene();
  b.json()["cameras"] = json::array(
      {{{"type", "orthographic"},
        {"orthographic", {{"xmag", 1.0}, {"ymag", 1.0}, {"znear", 0.0}, {"zfar", 10.0}}}}});
  b.addNode({{"camera", 0}, {"translation", {0.0, 2.0, 0.0}}, {"rotation", kLookDown}});
  const Scene scene = loadBuilt(b);
  RenderOptions options = albedoView(64, 64);
  const RenderResult img = render(scene, options);
  const float coverage = coveredPixels(img);
  EXPECT_EQ(coverage, 32.0f * 32.0f);
  EXPECT_EQ(img.coverage[pixelAt(img, {0.49f, 0.0f, 0.49f})], 1.0f);
}

TEST_F(Render, BlendCompositesFarToNearInAnyOrder) {
  // From the top: half-transparent red (y = 0.5) over half-transparent blue (y = 0.25) over
  // opaque green (y = 0), and a half-transparent quad under the green one, hidden.
  for (bool reversed : {false, true}) {
    GltfBuilder b;
    auto material = [&](glm::vec4 colour, bool blend) {
      json m = {{"pbrMetallicRoughness",
                 {{"baseColorFactor", {colour.r, colour.g, colour.b, colour.a}}}}};
      if (blend) m["alphaMode"] = "BLEND";
      return b.addMaterial(m);
    };
    const int red = material({1, 0, 0, 0.5f}, true), blue = material({0, 0, 1, 0.5f}, true);
    const int green = material({0, 1, 0, 1}, false), white = material({1, 1, 1, 0.5f}, true);
    std::vector<json> nodes = {
        {{"mesh", b.addMesh({makeQuad(0.5f, red)})}, {"translation", {0.0, 0.5, 0.0}}},
        {{"mesh", b.addMesh({makeQuad(1.0f, blue)})}, {"translation", {0.0, 0.25, 0.0}}},
        {{"mesh", b.addMesh({makeQuad(2.0f, green)})}},
        {{"mesh", b.addMesh({makeQuad(3.0f, white)})}, {"translation", {0.0, -0.25, 0.0}}}};
    if (reversed) std::reverse(nodes.begin(), nodes.end());
    for (json& node : nodes) b.addNode(node);
    addCamera(b, "top", {0.0f, 3.0f, 0.0f}, kLookDown);
    RenderOptions options = albedoView(64, 64);
    const RenderResult img = render(loadBuilt(b), options);
    auto expectNear = [&](glm::vec3 world, glm::vec3 want) {
      const glm::vec3 got = img.linear[pixelAt(img, world)];
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], 1e-6) << reversed << " " << c;
    };
    expectNear({0.0f, 0.5f, 0.0f}, {0.5f, 0.25f, 0.25f});
    expectNear({0.4f, 0.25f, 0.0f}, {0.0f, 0.5f, 0.5f});
    expectNear({0.8f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f});
    expectNear({1.3f, -0.25f, 0.0f}, {0.5f, 0.5f, 0.5f});  // over the black background
  }
}

TEST_F(Render, BackFacesOfSingleSidedMaterialsAreCulled) {
  for (bool doubleSided : {false, true}) {
    GltfBuilder b = makeQuadScene();
    setMaterialEverywhere(b, {{"doubleSided", doubleSided}});
    addCamera(b, "below", {0.0f, -1.5f, 0.0f}, kLookUp);
    const Scene scene = loadBuilt(b);
    RenderOptions options = albedoView(32, 32);
    const RenderResult img = render(scene, options);
    const float coverage = coveredPixels(img);
    if (doubleSided)
      EXPECT_GT(coverage, 100.0f);
    else
      EXPECT_EQ(coverage, 0.0f);
  }
}

TEST_F(Render, AlphaMaskCutsOut) {
  // Left column transparent, right column opaque.
  const std::vector<std::uint8_t> rgba = {255, 255, 255, 0, 255, 255, 255, 255,
                                          255, 255, 255, 0, 255, 255, 255, 255};
  GltfBuilder b = makeQuadScene();
  const int image = b.addImage({{"uri", pngDataUri(makePng(2, 2, rgba))}});
  const int texture = b.addTexture({{"source", image}});
  setMaterialEverywhere(b,
                        {{"alphaMode", "MASK"},
                         {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  const Scene scene = loadBuilt(b);
  RenderOptions options = albedoView(64, 64);
  const RenderResult img = render(scene, options);
  EXPECT_EQ(img.coverage[pixelAt(img, {-0.4f, 0.0f, 0.0f})], 0.0f);
  EXPECT_EQ(img.coverage[pixelAt(img, {0.4f, 0.0f, 0.0f})], 1.0f);
}

TEST_F(Render, AutomaticCameraFramesTheWholeScene) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, {5.0f, 0.0f, 0.0f})})}});
  b.addNode({{"mesh", b.addMesh({makeCube(1.0f, {-3.0f, 2.0f, 7.0f})})}});
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)})}, {"translation", {0.0, -1.0, -2.0}}});
  const Scene scene = loadBuilt(b);
  glm::vec3 lo, hi;
  scene.bounds(lo, hi);
  for (const glm::ivec2 size : {glm::ivec2(64, 48), glm::ivec2(40, 80), glm::ivec2(100, 20)}) {
    const Camera camera = frameSceneCamera(scene, static_cast<float>(size.x) / size.y);
    for (int k = 0; k < 8; ++k) {
      const glm::vec3 corner((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z);
      const glm::vec3 p = projectToImage(camera, size.x, size.y, corner);
      EXPECT_GT(p.z, camera.znear) << k;
      EXPECT_TRUE(p.x >= 0 && p.x <= size.x && p.y >= 0 && p.y <= size.y)
          << size.x << "x" << size.y << " corner " << k << " at " << p.x << ", " << p.y;
    }
    RenderOptions options = albedoView(size.x, size.y);
    const RenderResult img = render(scene, options);
    EXPECT_NE(img.cameraDescription.find("automatic"), std::string::npos);
    // Nothing drawn touches the image's border: the scene is framed, not cropped.
    for (int x = 0; x < size.x; ++x) {
      EXPECT_EQ(img.coverage[static_cast<std::size_t>(x)], 0.0f);
      EXPECT_EQ(img.coverage[static_cast<std::size_t>(size.y - 1) * size.x + x], 0.0f);
    }
  }
}

TEST_F(Render, SameImageForAnyThreadCount) {
  const Scene scene = loadBuilt(nearAndFarQuads(true));
  RenderOptions options = albedoView(96, 80);
  options.threads = 1;
  const RenderResult one = render(scene, options);
  options.threads = 0;  // all cores
  const RenderResult all = render(scene, options);
  EXPECT_EQ(one.linear, all.linear);
  EXPECT_EQ(one.display, all.display);
}

TEST_F(Render, ValidityViewShowsInvalidTexels) {
  GltfBuilder b = makeQuadScene();
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  // Two texels: the left (x < 0) valid, the right covered but invalid.
  const std::vector<std::uint8_t> validity =
      encodeValidityPng(2, 1, {1, 1}, std::vector<std::uint8_t>{1, 0});
  const Scene scene = baked(b, 2, 1, std::vector<glm::vec3>(2, glm::vec3(0.5f)), 1.0f, validity);
  ASSERT_GE(scene.materials[0].validityTexture.image, 0);
  RenderOptions options;
  options.width = 48;
  options.height = 48;
  options.view = RenderView::Validity;
  const RenderResult img = render(scene, options);
  const glm::vec3 left = img.display[pixelAt(img, {-0.3f, 0.0f, 0.0f})];
  const glm::vec3 right = img.display[pixelAt(img, {0.3f, 0.0f, 0.0f})];
  EXPECT_EQ(right, glm::vec3(1, 0, 0));
  EXPECT_EQ(left.r, left.g);  // grey
  EXPECT_GT(left.r, 0.2f);
  // A valid texel baked for the back of a double-sided surface shows violet-grey.
  const std::vector<std::uint8_t> back = encodeValidityPng(
      2, 1, {1, 1}, std::vector<std::uint8_t>{1, 1}, std::vector<std::uint8_t>{0, 1});
  const RenderResult sides =
      render(baked(b, 2, 1, std::vector<glm::vec3>(2, glm::vec3(0.5f)), 1.0f, back), options);
  const glm::vec3 front = sides.display[pixelAt(sides, {-0.3f, 0.0f, 0.0f})];
  const glm::vec3 fromBack = sides.display[pixelAt(sides, {0.3f, 0.0f, 0.0f})];
  EXPECT_EQ(front.r, front.g);
  EXPECT_NEAR(fromBack.r, front.r, 1e-6f);
  EXPECT_LT(fromBack.g, 0.8f * fromBack.r);
  EXPECT_NEAR(fromBack.b, fromBack.r, 1e-6f);

  // Without a mask the view is an error that says what is missing.
  const Scene plain = baked(b, 2, 1, std::vector<glm::vec3>(2, glm::vec3(0.5f)), 1.0f);
  try {
    render(plain, options);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("validity"), std::string::npos) << e.what();
  }
}

TEST_F(Render, BakedValidityShowsTheFloorInsideABox) {
  // A double-sided floor through the middle of a single-sided box without a bottom: the
  // floor's texels inside the box see its back faces, so the clean-up marks them invalid. Seen
  // from below, through the missing bottom and past the culled sides, they show red.
  GltfBuilder b;
  const int floorMaterial = b.addMaterial({{"doubleSided", true}});
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f, floorMaterial)})}});
  MeshData box = makeCube(0.5f);
  box.indices.erase(box.indices.begin() + 18, box.indices.begin() + 24);  // the -Y face
  b.addNode({{"mesh", b.addMesh({box})}});
  addCamera(b, "below", {0.0f, -3.0f, 0.0f}, kLookUp);
  b.writeGltf(dir_ / "scene.gltf");
  const Scene scene = loadScene(dir_ / "scene.gltf");
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 8.0f;
  const Atlas atlas = pack(scene, unwrap(scene, unwrapOptions));
  BakeOptions bakeOptions;
  bakeOptions.samples = 16;
  bakeOptions.bounces = 1;
  bakeOptions.skyRadiance = glm::vec3(1.0f);
  BakeResult result = bake(scene, atlas, bakeOptions);
  const PostStats post = cleanLightmaps(scene, atlas, result);
  for (const LightmapPage& page : result.pages) ASSERT_FALSE(page.valid.empty());
  // The files the CLI writes, made as the CLI makes them.
  BakeOutputOptions outputOptions;
  outputOptions.folder = dir_ / "baked";
  const AtlasStats stats = measureAtlas(scene, atlas, PackOptions{}.padding);
  writeOutputs(scene, encodeBakeOutputs(scene, atlas, stats, result, &post, outputOptions, {}));

  RenderOptions renderOptions;
  renderOptions.width = 64;
  renderOptions.height = 64;
  renderOptions.view = RenderView::Validity;
  const RenderResult img = render(loadScene(dir_ / "baked" / "scene.glb"), renderOptions);
  writeBytes(dir_ / "validity.png", encodeRenderPng(img));  // kept to look at if this fails
  EXPECT_EQ(img.display[pixelAt(img, {0.1f, 0.0f, 0.2f})], glm::vec3(1, 0, 0));
  const glm::vec3 outside = img.display[pixelAt(img, {0.9f, 0.0f, -0.9f})];
  EXPECT_EQ(outside.r, outside.g) << "grey: valid";
}

// A directional light map read through a normal map: a floor under a sun straight overhead,
// its normal map tilting every normal 30 degrees towards +u (+X), reads the flat light map x
// ((1 + cos 30) / 2)^3 (include/lightbake/directional.h, a delta light); without the normal
// map, the flat light map itself.
TEST_F(Render, DirectionalLightMapThroughANormalMap) {
  for (bool mapped : {false, true}) {
    GltfBuilder b = makeQuadScene();
    const double tilt = 30.0 * kPi / 180.0;
    json material = {{"pbrMetallicRoughness", {{"baseColorFactor", {1.0, 1.0, 1.0, 1.0}}}}};
    if (mapped) {
      auto code = [](double v) { return static_cast<std::uint8_t>(std::lround(127.5 * (v + 1))); };
      b.json()["images"].push_back(
          {{"uri", pngDataUri(solidPng(
                       2, 2, {code(std::sin(tilt)), code(0.0), code(std::cos(tilt)), 255}))}});
      b.json()["textures"].push_back({{"source", 0}});
      material["normalTexture"] = {{"index", 0}};
    }
    setMaterialEverywhere(b, material);
    addLight(b, {{"type", "directional"}, {"intensity", 1000.0}}, {{"rotation", kLookDown}});
    addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
    b.writeGltf(dir_ / "scene.gltf");
    const Scene scene = loadScene(dir_ / "scene.gltf");
    UnwrapOptions unwrapOptions;
    unwrapOptions.texelsPerUnit = 8.0f;
    const Atlas atlas = pack(scene, unwrap(scene, unwrapOptions));
    BakeOptions bakeOptions;
    bakeOptions.samples = 1;
    bakeOptions.bounces = 0;
    bakeOptions.directional = true;
    BakeResult result = bake(scene, atlas, bakeOptions);
    const PostStats post = cleanLightmaps(scene, atlas, result);
    BakeOutputOptions outputOptions;
    outputOptions.folder = dir_ / "baked";
    outputOptions.pngEncoding = PngEncoding::Rgbm;
    const AtlasStats stats = measureAtlas(scene, atlas, PackOptions{}.padding);
    writeOutputs(scene, encodeBakeOutputs(scene, atlas, stats, result, &post, outputOptions, {}));
    ASSERT_TRUE(fs::exists(dir_ / "baked" / "directional_0.exr"));
    const Scene reloaded = loadScene(dir_ / "baked" / "scene.glb");
    ASSERT_GE(reloaded.materials[0].directionalTexture.image, 0);
    EXPECT_EQ(reloaded.materials[0].normalTexture.image >= 0, mapped);

    RenderOptions options;
    options.width = 32;
    options.height = 32;
    options.view = RenderView::Lightmap;
    const RenderResult img = render(reloaded, options);
    const double flat = 1000.0 / kPi;
    const double expected = mapped ? flat * std::pow((1.0 + std::cos(tilt)) / 2.0, 3) : flat;
    for (const glm::vec3& at : {glm::vec3(0.0f), glm::vec3(0.2f, 0.0f, -0.1f)})
      EXPECT_NEAR(img.linear[pixelAt(img, at)].g, expected, 0.02 * expected)
          << (mapped ? "normal-mapped" : "flat");
  }
}

TEST_F(Render, ChartsViewColoursEachChart) {
  // Two quads far apart: two light-map islands, two colours.
  GltfBuilder b;
  const int mesh = b.addMesh({makeQuad(1.0f)});
  b.addNode({{"mesh", mesh}, {"translation", {-1.0, 0.0, 0.0}}});
  b.addNode({{"mesh", mesh}, {"translation", {1.0, 0.0, 0.0}}});
  addCamera(b, "top", {0.0f, 3.0f, 0.0f}, kLookDown);
  const Scene scene = baked(b, 8, 8, std::vector<glm::vec3>(64, glm::vec3(1.0f)), 4.0f);
  RenderOptions options;
  options.width = 96;
  options.height = 64;
  options.view = RenderView::Charts;
  const RenderResult img = render(scene, options);
  // The texel checker darkens every other texel by a quarter; compare the bright ones.
  auto brightest = [&](glm::vec3 world) {
    glm::vec3 best(0.0f);
    for (float dx : {-0.1f, -0.05f, 0.0f, 0.05f, 0.1f}) {
      const glm::vec3 c = img.display[pixelAt(img, world + glm::vec3(dx, 0.0f, 0.0f))];
      if (c.r + c.g + c.b > best.r + best.g + best.b) best = c;
    }
    return best;
  };
  const glm::vec3 left = brightest({-1.0f, 0.0f, 0.1f});
  EXPECT_EQ(left, brightest({-1.2f, 0.0f, -0.3f}));  // one chart, one colour
  EXPECT_NE(left, brightest({1.0f, 0.0f, 0.1f}));
}

TEST_F(Render, Errors) {
  EXPECT_THROW(loadScene(dir_ / "missing.glb"), Error);

  GltfBuilder b = makeQuadScene();
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  addCamera(b, "side", {0.0f, 0.0f, 2.0f}, json::array({0.0, 0.0, 0.0, 1.0}));
  const Scene scene = loadBuilt(b);
  RenderOptions options;
  options.width = 16;
  options.height = 16;
  options.camera = "nope";
  try {
    render(scene, options);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("\"nope\""), std::string::npos) << message;
    EXPECT_NE(message.find("\"top\", \"side\""), std::string::npos) << message;
  }
  options.camera = "side";
  EXPECT_NE(render(scene, options).cameraDescription.find("\"side\""), std::string::npos);

  // No light map: the light-map view has nothing to show; the lit view warns and goes unlit.
  options.camera.clear();
  options.view = RenderView::Lightmap;
  EXPECT_THROW(render(scene, options), Error);
  options.view = RenderView::Charts;
  EXPECT_THROW(render(scene, options), Error);
  options.view = RenderView::Lit;
  const RenderResult unlit = render(scene, options);
  ASSERT_EQ(unlit.warnings.size(), 1u);
  EXPECT_NE(unlit.warnings[0].find("no light map"), std::string::npos);
  EXPECT_EQ(unlit.linear[pixelAt(unlit, glm::vec3(0.0f))], glm::vec3(kDefaultAlbedo));

  options.width = 0;
  EXPECT_THROW(render(scene, options), Error);
  options.width = 16;
  options.supersample = 0;
  EXPECT_THROW(render(scene, options), Error);

  // A light map that names a texture the file does not have.
  GltfBuilder broken = makeQuadScene();
  setMaterialEverywhere(broken, {{"extensions", {{"MOZ_lightmap", {{"index", 7}}}}}});
  broken.writeGltf(dir_ / "broken.gltf");
  try {
    loadScene(dir_ / "broken.gltf");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("MOZ_lightmap"), std::string::npos) << e.what();
  }
}

TEST_F(Render, ScaledCameraNodeGivesTheSameView) {
  RenderOptions options = albedoView(32, 32);
  std::vector<glm::vec3> images[2];
  for (int scaled = 0; scaled < 2; ++scaled) {
    GltfBuilder b = nearAndFarQuads(true);
    if (scaled) b.json()["nodes"].back()["scale"] = {3.0, 0.5, 2.0};
    images[scaled] = render(loadBuilt(b), options).linear;
  }
  // The same up to rounding: at most a few edge samples may land the other way.
  float difference = 0.0f;
  for (std::size_t i = 0; i < images[0].size(); ++i)
    difference += glm::length(images[0][i] - images[1][i]);
  EXPECT_LT(difference, 1.0f);
}

TEST_F(Render, HeightFollowsTheCameraAspectRatio) {
  GltfBuilder b = makeQuadScene();
  addCamera(b, "top", {0.0f, 1.5f, 0.0f}, kLookDown);
  b.json()["cameras"][0]["perspective"]["aspectRatio"] = 2.0;
  const Scene scene = loadBuilt(b);
  RenderOptions options;
  options.width = 64;
  options.height = 0;
  const RenderResult img = render(scene, options);
  EXPECT_EQ(img.height, 32);
  options.autoCamera = true;
  EXPECT_EQ(render(scene, options).height, 48);
}

}  // namespace
}  // namespace lightbake::test

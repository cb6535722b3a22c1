// loadScene on valid input: every case builds a small scene in code (glTF through GltfBuilder, OBJ
// as text), loads it and compares what the importer made against answers worked out by hand from
// the scene's numbers (noted beside each expectation).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/scene.h>

#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr float kEps = 1e-5f;
constexpr double kSqrtHalf = 0.70710678118654752;  // sin 45 degrees = cos 45 degrees

// ---------------------------------------------------------------------------------------------
// Helpers.

::testing::AssertionResult near3(const glm::vec3& got, const glm::vec3& want, float eps = kEps) {
  if (glm::all(glm::lessThanEqual(glm::abs(got - want), glm::vec3(eps))))
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "got (" << got.x << ", " << got.y << ", " << got.z << "), want (" << want.x << ", "
         << want.y << ", " << want.z << ")";
}

::testing::AssertionResult near2(const glm::vec2& got, const glm::vec2& want, float eps = kEps) {
  if (std::abs(got.x - want.x) <= eps && std::abs(got.y - want.y) <= eps)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "got (" << got.x << ", " << got.y << "), want (" << want.x << ", " << want.y << ")";
}

// Unnormalised geometric normal (twice the area) of triangle t in world space, from the stored
// corner order.
glm::vec3 faceCross(const Scene& s, std::size_t t) {
  const glm::uvec3 v = s.triangles[t];
  return glm::cross(s.positions[v.y] - s.positions[v.x], s.positions[v.z] - s.positions[v.x]);
}
glm::vec3 faceNormal(const Scene& s, std::size_t t) {
  return glm::normalize(faceCross(s, t));
}
float triangleArea(const Scene& s, std::size_t t) {
  return 0.5f * glm::length(faceCross(s, t));
}

// The Scene vertex of instance `inst` whose sourceVertex is `source` (glTF with NORMAL: one
// Scene vertex per source vertex).
std::uint32_t vertexOfSource(const Scene& s, const PrimitiveInstance& inst, std::uint32_t source) {
  for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v)
    if (s.sourceVertex[v] == source) return v;
  ADD_FAILURE() << "no vertex with sourceVertex " << source;
  return inst.firstVertex;
}

// Index of the first vertex at `p` (exactly, up to kEps), or -1.
int vertexAt(const Scene& s, const glm::vec3& p) {
  for (std::size_t v = 0; v < s.positions.size(); ++v)
    if (glm::all(glm::lessThanEqual(glm::abs(s.positions[v] - p), glm::vec3(kEps))))
      return static_cast<int>(v);
  return -1;
}

const Material* materialNamed(const Scene& s, const std::string& name) {
  for (const Material& m : s.materials)
    if (m.name == name) return &m;
  return nullptr;
}
const Light* lightNamed(const Scene& s, const std::string& name) {
  for (const Light& l : s.lights)
    if (l.name == name) return &l;
  return nullptr;
}

// The array that sizes of a Scene must agree on.
void expectConsistent(const Scene& s) {
  const std::size_t nv = s.positions.size(), nt = s.triangles.size();
  EXPECT_EQ(s.normals.size(), nv);
  EXPECT_EQ(s.texcoords0.size(), nv);
  EXPECT_TRUE(s.texcoords1.empty() || s.texcoords1.size() == nv);
  EXPECT_EQ(s.sourceVertex.size(), nv);
  EXPECT_EQ(s.triangleMaterial.size(), nt);
  EXPECT_EQ(s.triangleSurface.size(), nt);
  EXPECT_EQ(s.triangleInstance.size(), nt);
  EXPECT_EQ(s.triangleDegenerate.size(), nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) ASSERT_LT(s.triangles[t][k], nv) << "triangle " << t;
}

// Appends `bytes` to the builder's buffer as a new 4-aligned bufferView plus an accessor over
// it; returns the accessor index.
int addAccessor(GltfBuilder& b, const void* data, std::size_t bytes, int componentType,
                const std::string& type, std::size_t count, bool normalized = false) {
  while (b.buffer().size() % 4 != 0) b.buffer().push_back(0);
  const std::size_t offset = b.buffer().size();
  b.buffer().resize(offset + bytes);
  std::memcpy(b.buffer().data() + offset, data, bytes);
  json& doc = b.json();
  doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
  const int view = static_cast<int>(doc["bufferViews"].size()) - 1;
  json accessor = {
      {"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", type}};
  if (normalized) accessor["normalized"] = true;
  doc["accessors"].push_back(accessor);
  return static_cast<int>(doc["accessors"].size()) - 1;
}

int addUv1(GltfBuilder& b, int mesh, int primitive, const std::vector<glm::vec2>& uv) {
  const int accessor =
      addAccessor(b, uv.data(), uv.size() * sizeof(glm::vec2), kFloat, "VEC2", uv.size());
  b.json()["meshes"][mesh]["primitives"][primitive]["attributes"]["TEXCOORD_1"] = accessor;
  return accessor;
}

// A bufferView holding `bytes` (for an image); returns its index.
int addRawView(GltfBuilder& b, const std::vector<std::uint8_t>& bytes) {
  while (b.buffer().size() % 4 != 0) b.buffer().push_back(0);
  const std::size_t offset = b.buffer().size();
  b.buffer().insert(b.buffer().end(), bytes.begin(), bytes.end());
  b.json()["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes.size()}});
  return static_cast<int>(b.json()["bufferViews"].size()) - 1;
}

// Rows top to bottom: red, green / blue, translucent grey.
const std::vector<std::uint8_t> kPixels2x2 = {255, 0, 0,   255, 0,  255, 0,  255,
                                              0,   0, 255, 255, 10, 20,  30, 40};
// A 1x1 opaque yellow image.
const std::vector<std::uint8_t> kPixelYellow = {255, 255, 0, 255};

// A bent pair: triangle A on the floor (y = 0) facing +Y, triangle B on the wall x = 0 facing +X,
// sharing the edge (0,0,0)-(0,0,1), as an indexed mesh of 4 vertices.
MeshData makeBentPair(bool withNormals) {
  MeshData m;
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
  m.indices = {0, 1, 2, 1, 0, 3};
  if (withNormals) {
    // Smooth normals at the shared edge are fine: surfaces use the geometry, not these.
    m.normals = {glm::normalize(glm::vec3(1, 1, 0)),
                 glm::normalize(glm::vec3(1, 1, 0)),
                 {0, 1, 0},
                 {1, 0, 0}};
  }
  return m;
}

class Io : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(std::string("io_") +
                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }
  // Writes `b` as <dir>/<name> (.glb, or .gltf with an external .bin or a data URI) and loads it.
  Scene load(const GltfBuilder& b, const std::string& name = "scene.gltf", bool embed = false) {
    const fs::path path = dir_ / name;
    b.write(path, embed);
    Scene s = loadScene(path);
    expectConsistent(s);
    return s;
  }
  Scene loadObj(const std::string& obj, const std::string& mtlName = "",
                const std::string& mtl = "") {
    if (!mtlName.empty()) writeText(dir_ / mtlName, mtl);
    writeText(dir_ / "scene.obj", obj);
    Scene s = loadScene(dir_ / "scene.obj");
    expectConsistent(s);
    return s;
  }
  fs::path dir_;
};

// ---------------------------------------------------------------------------------------------
// Transforms.

TEST_F(Io, NodeHierarchyComposesTrsAndMatrix) {
  GltfBuilder b;
  MeshData tri;
  // Local triangle a, b, c; its local face normal cross(b - a, c - a) = (2, 2, 1).
  tri.positions = {{1, 0, 0}, {0, 1, 0}, {0, 0, 2}};
  tri.normals.assign(3, glm::normalize(glm::vec3(2, 2, 1)));
  tri.indices = {0, 1, 2};
  const int mesh = b.addMesh({tri}, "tri");
  // Child: column-major matrix = translate(1, 0, 0) * scale(1, 1, 0.5).
  const int child = b.addNode({{"name", "child"},
                               {"mesh", mesh},
                               {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0.5, 0, 1, 0, 0, 1}}});
  // Parent: T(1, 2, 3) * R(90 degrees about +Z) * S(2, 3, 1).
  b.addNode({{"name", "parent"},
             {"translation", {1, 2, 3}},
             {"rotation", {0, 0, kSqrtHalf, kSqrtHalf}},
             {"scale", {2, 3, 1}},
             {"children", {child}}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 1u);
  ASSERT_EQ(s.instances.size(), 1u);
  const PrimitiveInstance& inst = s.instances[0];
  EXPECT_EQ(inst.node, child);
  EXPECT_FALSE(inst.flipsWinding);  // det = 2 * 3 * 0.5 > 0

  // World = T * Rz * S * Mc; Rz maps (x, y, z) to (-y, x, z).
  //   a (1,0,0): Mc (2,0,0)  S (4,0,0)  Rz (0,4,0)   T (1,6,3)
  //   b (0,1,0): Mc (1,1,0)  S (2,3,0)  Rz (-3,2,0)  T (-2,4,3)
  //   c (0,0,2): Mc (1,0,1)  S (2,0,1)  Rz (0,2,1)   T (1,4,4)
  const glm::vec3 want[3] = {{1, 6, 3}, {-2, 4, 3}, {1, 4, 4}};
  for (std::uint32_t i = 0; i < 3; ++i)
    EXPECT_TRUE(near3(s.positions[vertexOfSource(s, inst, i)], want[i])) << "vertex " << i;

  // Normal matrix (Rz D)^-T = Rz D^-1 with D = diag(2, 3, 0.5): (2,2,1) -> (1, 2/3, 2) ->
  // (-2/3, 1, 2), i.e. (-2, 3, 6) / 7. That is also cross(b' - a', c' - a') =
  // cross((-3,-2,0), (0,-2,1)) = (-2, 3, 6): the normal stays perpendicular to the surface.
  const glm::vec3 wantNormal = glm::vec3(-2, 3, 6) / 7.0f;
  for (std::uint32_t i = 0; i < 3; ++i) {
    const glm::vec3 n = s.normals[vertexOfSource(s, inst, i)];
    EXPECT_TRUE(near3(n, wantNormal)) << "normal " << i;
    EXPECT_NEAR(glm::length(n), 1.0f, kEps);
  }
  EXPECT_TRUE(near3(faceNormal(s, 0), wantNormal));
  // worldFromLocal's translation column: T + Rz S (1, 0, 0) = (1,2,3) + (0,2,0).
  EXPECT_TRUE(near3(glm::vec3(inst.worldFromLocal[3]), glm::vec3(1, 4, 3)));
}

TEST_F(Io, NegativeDeterminantFlipsWinding) {
  GltfBuilder b;
  MeshData noNormals;  // one triangle facing +Y in local space, no NORMAL
  noNormals.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}};
  const int mesh = b.addMesh({makeQuad(), noNormals}, "mirrored");
  b.addNode({{"name", "mirror"}, {"mesh", mesh}, {"scale", {-1, 1, 1}}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 3u);
  ASSERT_EQ(s.instances.size(), 2u);
  for (const PrimitiveInstance& inst : s.instances) EXPECT_TRUE(inst.flipsWinding);
  // Mirroring x keeps +Y normals +Y (diag(-1,1,1)^-T = diag(-1,1,1)); the mirrored triangles
  // would face -Y in source order, so the importer must reverse them to face +Y again.
  for (std::size_t t = 0; t < s.triangleCount(); ++t) {
    EXPECT_TRUE(near3(faceNormal(s, t), glm::vec3(0, 1, 0))) << "triangle " << t;
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 n = s.normals[s.triangles[t][k]];
      EXPECT_TRUE(near3(n, glm::vec3(0, 1, 0))) << "triangle " << t << " corner " << k;
      EXPECT_GT(glm::dot(n, faceCross(s, t)), 0.0f);
    }
  }
  // The quad's corner (-0.5, 0, 0.5) lands at (0.5, 0, 0.5).
  EXPECT_GE(vertexAt(s, {0.5f, 0, 0.5f}), 0);
  EXPECT_GE(vertexAt(s, {-1, 0, 0}), 0);  // the extra triangle's (1, 0, 0)
}

// ---------------------------------------------------------------------------------------------
// Primitive modes.

TEST_F(Io, TriangleStripAndFan) {
  GltfBuilder b;
  MeshData strip;  // zig-zag along +X; (v0, v1, v2) is counter-clockwise seen from +Y
  strip.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 0, 1}, {2, 0, 0}, {2, 0, 1}};
  strip.indices = {0, 1, 2, 3, 4, 5};
  strip.mode = kModeTriangleStrip;
  MeshData fan;  // centre, then a half ring from +X through -Z to -X (counter-clockwise from +Y)
  fan.positions = {{0, 0, 0}, {1, 0, 0}, {1, 0, -1}, {0, 0, -1}, {-1, 0, -1}, {-1, 0, 0}};
  fan.normals.assign(6, glm::vec3(0, 1, 0));
  fan.mode = kModeTriangleFan;  // and non-indexed
  const int mesh = b.addMesh({strip, fan}, "strip_fan");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.instances.size(), 2u);
  // n vertices make n - 2 triangles in both modes.
  EXPECT_EQ(s.instances[0].triangleCount, 4u);
  EXPECT_EQ(s.instances[1].triangleCount, 4u);
  EXPECT_EQ(s.stats.sourceTriangles, 8u);
  float stripArea = 0, fanArea = 0;
  for (std::size_t t = 0; t < s.triangleCount(); ++t) {
    EXPECT_TRUE(near3(faceNormal(s, t), glm::vec3(0, 1, 0))) << "triangle " << t;
    EXPECT_NEAR(triangleArea(s, t), 0.5f, kEps) << "triangle " << t;
    (s.triangleInstance[t] == 0 ? stripArea : fanArea) += triangleArea(s, t);
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(near3(s.normals[s.triangles[t][k]], {0, 1, 0}));
  }
  EXPECT_NEAR(stripArea, 2.0f, kEps);  // the 2 x 1 rectangle
  EXPECT_NEAR(fanArea, 2.0f, kEps);    // the 2 x 1 rectangle (-1..1) x (-1..0)
  // Every triangle of the strip uses three consecutive strip vertices; triangle i covers the
  // strip vertices i, i+1, i+2 in some order.
  const PrimitiveInstance& st = s.instances[0];
  for (std::uint32_t i = 0; i < 4; ++i) {
    std::set<std::uint32_t> got;
    for (int k = 0; k < 3; ++k) got.insert(s.sourceVertex[s.triangles[st.firstTriangle + i][k]]);
    EXPECT_EQ(got, (std::set<std::uint32_t>{i, i + 1, i + 2})) << "strip triangle " << i;
  }
  // Every fan triangle uses the centre.
  const PrimitiveInstance& fi = s.instances[1];
  for (std::uint32_t i = 0; i < 4; ++i) {
    const glm::uvec3 t = s.triangles[fi.firstTriangle + i];
    EXPECT_TRUE(s.sourceVertex[t.x] == 0 || s.sourceVertex[t.y] == 0 || s.sourceVertex[t.z] == 0)
        << "fan triangle " << i;
  }
}

TEST_F(Io, NonIndexedTrianglesAndIgnoredPoints) {
  GltfBuilder b;
  MeshData tris;  // two separate triangles, no indices
  tris.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0, 1, -1}};
  tris.normals.assign(6, glm::vec3(0, 1, 0));
  MeshData points;
  points.positions = {{5, 5, 5}, {6, 6, 6}, {7, 7, 7}};
  points.mode = kModePoints;
  const int mesh = b.addMesh({tris, points}, "mixed");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  EXPECT_EQ(s.stats.ignoredPrimitives, 1u);
  bool warned = false;
  for (const std::string& w : s.warnings)
    if (w.find("primitives[1]") != std::string::npos) warned = true;
  EXPECT_TRUE(warned) << "no warning names meshes[0].primitives[1]";
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.instances[0].primitive, 0);
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.vertexCount(), 6u);
  // Non-indexed: triangle k is vertices 3k, 3k+1, 3k+2.
  for (std::uint32_t t = 0; t < 2; ++t) {
    std::set<std::uint32_t> got;
    for (int k = 0; k < 3; ++k) got.insert(s.sourceVertex[s.triangles[t][k]]);
    EXPECT_EQ(got, (std::set<std::uint32_t>{3 * t, 3 * t + 1, 3 * t + 2}));
    EXPECT_TRUE(near3(faceNormal(s, t), glm::vec3(0, 1, 0)));
  }
  // The points are not part of the geometry.
  glm::vec3 lo, hi;
  s.bounds(lo, hi);
  EXPECT_TRUE(near3(lo, {0, 0, -1}));
  EXPECT_TRUE(near3(hi, {1, 1, 1}));
}

// ---------------------------------------------------------------------------------------------
// Vertex attributes.

TEST_F(Io, MissingNormalsGiveFlatFaceNormals) {
  GltfBuilder b;
  const int mesh = b.addMesh({makeBentPair(/*withNormals=*/false)}, "bent");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 2u);
  // Flat shading: the shared edge's vertices are split, one copy per triangle.
  EXPECT_EQ(s.vertexCount(), 6u);
  // Triangle 0 (floor): cross((0,0,1), (1,0,0)) = (0,1,0). Triangle 1 (wall):
  // cross((0,0,-1), (0,1,-1)) = (1,0,0). Each corner gets its own triangle's normal, no average.
  const glm::vec3 want[2] = {{0, 1, 0}, {1, 0, 0}};
  for (std::size_t t = 0; t < 2; ++t) {
    EXPECT_TRUE(near3(faceNormal(s, t), want[t])) << "triangle " << t;
    for (int k = 0; k < 3; ++k)
      EXPECT_TRUE(near3(s.normals[s.triangles[t][k]], want[t]))
          << "triangle " << t << " corner " << k;
  }
}

TEST_F(Io, Texcoord0FloatAndNormalizedUnsignedShort) {
  GltfBuilder b;
  const int floatMesh = b.addMesh({makeQuad()}, "float_uv");
  MeshData q = makeQuad();
  q.uv0.clear();
  const int shortMesh = b.addMesh({q}, "short_uv");
  const std::uint16_t raw[8] = {0, 65535, 65535, 32768, 16384, 0, 0, 1};
  const int acc = addAccessor(b, raw, sizeof(raw), kUnsignedShort, "VEC2", 4, /*normalized=*/true);
  b.json()["meshes"][shortMesh]["primitives"][0]["attributes"]["TEXCOORD_0"] = acc;
  b.addNode({{"mesh", floatMesh}});
  b.addNode({{"mesh", shortMesh}, {"translation", {2, 0, 0}}});
  const Scene s = load(b);
  ASSERT_EQ(s.instances.size(), 2u);
  const std::vector<glm::vec2> floatUv = makeQuad().uv0;  // (0,1) (1,1) (1,0) (0,0)
  const glm::vec2 shortUv[4] = {{0.0f, 1.0f},             // 0/65535, 65535/65535
                                {1.0f, 32768.0f / 65535.0f},
                                {16384.0f / 65535.0f, 0.0f},
                                {0.0f, 1.0f / 65535.0f}};
  for (std::uint32_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(near2(s.texcoords0[vertexOfSource(s, s.instances[0], i)], floatUv[i], 0.0f));
    EXPECT_TRUE(near2(s.texcoords0[vertexOfSource(s, s.instances[1], i)], shortUv[i], 1e-7f))
        << "vertex " << i;
  }
  EXPECT_TRUE(s.texcoords1.empty());  // nobody has TEXCOORD_1
}

TEST_F(Io, Texcoord1WhenEveryPrimitiveHasIt) {
  const std::vector<glm::vec2> uv1a = {{0.1f, 0.2f}, {0.3f, 0.4f}, {0.5f, 0.6f}, {0.7f, 0.8f}};
  const std::vector<glm::vec2> uv1b = {{0.9f, 0.1f}, {0.8f, 0.2f}, {0.7f, 0.3f}, {0.6f, 0.4f}};
  auto build = [&](bool both) {
    GltfBuilder b;
    MeshData second = makeQuad();
    for (glm::vec3& p : second.positions) p.y += 1.0f;
    const int mesh = b.addMesh({makeQuad(), second}, "two");
    addUv1(b, mesh, 0, uv1a);
    if (both) addUv1(b, mesh, 1, uv1b);
    b.addNode({{"mesh", mesh}});
    return b;
  };
  {
    const Scene s = load(build(true), "both.gltf");
    ASSERT_EQ(s.instances.size(), 2u);
    ASSERT_EQ(s.texcoords1.size(), s.vertexCount());
    for (std::uint32_t i = 0; i < 4; ++i) {
      EXPECT_TRUE(near2(s.texcoords1[vertexOfSource(s, s.instances[0], i)], uv1a[i], 0.0f));
      EXPECT_TRUE(near2(s.texcoords1[vertexOfSource(s, s.instances[1], i)], uv1b[i], 0.0f));
    }
  }
  {
    const Scene s = load(build(false), "one.gltf");
    ASSERT_EQ(s.instances.size(), 2u);
    EXPECT_TRUE(s.texcoords1.empty()) << s.texcoords1.size() << " TEXCOORD_1 entries";
  }
}

// ---------------------------------------------------------------------------------------------
// Materials.

TEST_F(Io, MaterialsFactorsTexturesAndDefault) {
  GltfBuilder b;
  b.json()["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  const int uriImage =
      b.addImage({{"name", "checker"},
                  {"uri", "data:image/png;base64," + base64Encode(makePng(2, 2, kPixels2x2))}});
  const int viewImage = b.addImage(
      {{"bufferView", addRawView(b, makePng(1, 1, kPixelYellow))}, {"mimeType", "image/png"}});
  const int uriTexture = b.addTexture({{"source", uriImage}});
  const int viewTexture = b.addTexture({{"source", viewImage}});
  const int painted = b.addMaterial(
      {{"name", "painted"},
       {"pbrMetallicRoughness",
        {{"baseColorFactor", {0.2, 0.4, 0.6, 0.8}}, {"baseColorTexture", {{"index", uriTexture}}}}},
       {"emissiveFactor", {0.5, 0.25, 1.0}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}},
       {"alphaMode", "MASK"},
       {"alphaCutoff", 0.3},
       {"doubleSided", true}});
  const int yellow =
      b.addMaterial({{"name", "yellow"},
                     {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", viewTexture}}}}}});
  MeshData second = makeQuad(1.0f, yellow);
  MeshData third = makeQuad();  // no material
  for (glm::vec3& p : second.positions) p.x += 2.0f;
  for (glm::vec3& p : third.positions) p.x += 4.0f;
  const int mesh = b.addMesh({makeQuad(1.0f, painted), second, third}, "three");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  for (const std::string& w : s.warnings) ADD_FAILURE() << "unexpected warning: " << w;

  ASSERT_EQ(s.images.size(), 2u);
  EXPECT_EQ(s.images[0].width, 2);
  EXPECT_EQ(s.images[0].height, 2);
  EXPECT_EQ(s.images[0].rgba, kPixels2x2);
  EXPECT_EQ(s.images[1].width, 1);
  EXPECT_EQ(s.images[1].height, 1);
  EXPECT_EQ(s.images[1].rgba, kPixelYellow);

  ASSERT_EQ(s.materials.size(), 3u);  // two from the file, one default
  const Material& p = s.materials[0];
  EXPECT_EQ(p.name, "painted");
  EXPECT_EQ(p.sourceMaterial, 0);
  EXPECT_TRUE(near3(glm::vec3(p.baseColorFactor), {0.2f, 0.4f, 0.6f}));
  EXPECT_NEAR(p.baseColorFactor.a, 0.8f, kEps);
  EXPECT_EQ(p.baseColorTexture.image, uriImage);
  EXPECT_EQ(p.baseColorTexture.texCoord, 0);
  EXPECT_EQ(p.emissiveTexture.image, -1);
  EXPECT_TRUE(near3(p.emissiveFactor, {0.5f, 0.25f, 1.0f}));
  EXPECT_NEAR(p.emissiveStrength, 4.0f, kEps);
  EXPECT_TRUE(near3(p.emission(), {2.0f, 1.0f, 4.0f}));  // factor x 4
  EXPECT_EQ(p.alphaMode, AlphaMode::Mask);
  EXPECT_NEAR(p.alphaCutoff, 0.3f, kEps);
  EXPECT_TRUE(p.doubleSided);

  const Material& y = s.materials[1];
  EXPECT_EQ(y.name, "yellow");
  EXPECT_EQ(y.baseColorTexture.image, viewImage);
  EXPECT_EQ(y.baseColorFactor, glm::vec4(1.0f));  // glTF default factor
  EXPECT_EQ(y.alphaMode, AlphaMode::Opaque);
  EXPECT_FALSE(y.doubleSided);
  EXPECT_EQ(y.emission(), glm::vec3(0.0f));

  const Material& d = s.materials[2];
  EXPECT_EQ(d.sourceMaterial, -1);
  // No material: grey 0.8 (kDefaultAlbedo), not glTF's white, which would never let light end.
  EXPECT_EQ(d.baseColorFactor, glm::vec4(glm::vec3(kDefaultAlbedo), 1.0f));
  EXPECT_EQ(d.baseColorTexture.image, -1);
  EXPECT_EQ(d.emission(), glm::vec3(0.0f));
  EXPECT_EQ(d.alphaMode, AlphaMode::Opaque);

  ASSERT_EQ(s.triangleCount(), 6u);
  for (std::size_t t = 0; t < 6; ++t)
    EXPECT_EQ(s.triangleMaterial[t], s.triangleInstance[t]) << "triangle " << t;
}

// ---------------------------------------------------------------------------------------------
// Lights and cameras.

// KHR_lights_punctual's ranges: 0 <= innerConeAngle < outerConeAngle <= pi/2; our extras'
// sun diameter up to 90 degrees. Each violation is an error naming the light and the rule.
TEST_F(Io, LightValuesOutsideTheirRangesAreErrors) {
  struct Case {
    json light;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {{{"type", "spot"}, {"spot", {{"innerConeAngle", 0.6}, {"outerConeAngle", 0.6}}}}, "cone"},
      {{{"type", "spot"}, {"spot", {{"innerConeAngle", -0.1}, {"outerConeAngle", 0.6}}}}, "cone"},
      {{{"type", "spot"}, {"spot", {{"innerConeAngle", 0.1}, {"outerConeAngle", 2.0}}}}, "cone"},
      {{{"type", "point"}, {"intensity", -1.0}}, "intensity"},
      // Our extension's values must be numbers: a string is not silently the default.
      {{{"type", "point"}, {"extras", {{"lightbake", {{"radius", "x"}}}}}}, "radius"},
      {{{"type", "directional"}, {"extras", {{"lightbake", {{"angularDiameter", 179.0}}}}}},
       "angularDiameter"},
  };
  for (const Case& c : cases) {
    GltfBuilder b = makeQuadScene();
    json light = c.light;
    light["name"] = "odd";
    b.json()["extensionsUsed"] = {"KHR_lights_punctual"};
    // json::array: a braced {light} is a one-element array to g++ but a copy of `light` to clang.
    b.json()["extensions"]["KHR_lights_punctual"]["lights"] = json::array({light});
    b.addNode({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    try {
      load(b);
      ADD_FAILURE() << "accepted " << light.dump();
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("\"odd\""), std::string::npos) << message;
      EXPECT_NE(message.find(c.needle), std::string::npos) << message;
    }
  }
}

TEST_F(Io, PunctualLights) {
  GltfBuilder b = makeQuadScene();
  b.json()["extensionsUsed"] = {"KHR_lights_punctual"};
  b.json()["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"name", "bulb"},
       {"type", "point"},
       {"color", {1.0, 0.5, 0.25}},
       {"intensity", 100.0},
       {"range", 10.0},
       {"extras", {{"lightbake", {{"radius", 0.05}}}}}},
      {{"name", "torch"},
       {"type", "spot"},
       {"intensity", 50.0},
       {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.6}}}},
      {{"name", "sun"}, {"type", "directional"}, {"intensity", 3.0}}};
  auto lightNode = [](int light) {
    return json{{"extensions", {{"KHR_lights_punctual", {{"light", light}}}}}};
  };
  json bulb = lightNode(0);
  bulb["translation"] = {1, 2, 3};
  json torch = lightNode(1);
  torch["translation"] = {0, 5, 0};
  torch["rotation"] = {-kSqrtHalf, 0, 0, kSqrtHalf};  // -90 degrees about X: -Z turns to -Y
  json sun = lightNode(2);
  sun["translation"] = {7, 8, 9};
  sun["rotation"] = {0, kSqrtHalf, 0, kSqrtHalf};  // +90 degrees about Y: -Z turns to -X
  const int bulbNode = b.addNode(bulb);
  b.addNode(torch);
  b.addNode(sun);
  const Scene s = load(b);
  ASSERT_EQ(s.lights.size(), 3u);

  const Light* point = lightNamed(s, "bulb");
  ASSERT_NE(point, nullptr);
  EXPECT_EQ(point->type, LightType::Point);
  EXPECT_TRUE(near3(point->position, {1, 2, 3}));
  EXPECT_TRUE(near3(point->color, {1.0f, 0.5f, 0.25f}));
  EXPECT_FLOAT_EQ(point->intensity, 100.0f);
  EXPECT_FLOAT_EQ(point->rangeMetres, 10.0f);
  EXPECT_FLOAT_EQ(point->radiusMetres, 0.05f);
  EXPECT_EQ(point->sourceNode, bulbNode);

  const Light* spot = lightNamed(s, "torch");
  ASSERT_NE(spot, nullptr);
  EXPECT_EQ(spot->type, LightType::Spot);
  EXPECT_TRUE(near3(spot->position, {0, 5, 0}));
  EXPECT_TRUE(near3(spot->direction, {0, -1, 0}));
  EXPECT_FLOAT_EQ(spot->innerConeAngle, 0.2f);
  EXPECT_FLOAT_EQ(spot->outerConeAngle, 0.6f);
  EXPECT_FLOAT_EQ(spot->intensity, 50.0f);
  EXPECT_TRUE(near3(spot->color, {1, 1, 1}));  // default colour
  EXPECT_FLOAT_EQ(spot->rangeMetres, 0.0f);    // default: infinite
  EXPECT_FLOAT_EQ(spot->radiusMetres, 0.0f);   // no extras

  const Light* dir = lightNamed(s, "sun");
  ASSERT_NE(dir, nullptr);
  EXPECT_EQ(dir->type, LightType::Directional);
  EXPECT_TRUE(near3(dir->direction, {-1, 0, 0}));
  EXPECT_FLOAT_EQ(dir->intensity, 3.0f);
}

TEST_F(Io, PerspectiveCameras) {
  GltfBuilder b = makeQuadScene();
  b.json()["cameras"] = {
      {{"name", "main"},
       {"type", "perspective"},
       {"perspective", {{"yfov", 0.9}, {"aspectRatio", 1.5}, {"znear", 0.05}, {"zfar", 200.0}}}},
      {{"name", "bare"},
       {"type", "perspective"},
       {"perspective", {{"yfov", 0.5}, {"znear", 0.1}}}}};
  const int mainNode = b.addNode(
      {{"camera", 0}, {"translation", {1, 2, 3}}, {"rotation", {0, kSqrtHalf, 0, kSqrtHalf}}});
  b.addNode({{"camera", 1}});
  const Scene s = load(b);
  ASSERT_EQ(s.cameras.size(), 2u);
  const Camera& c = s.cameras[0].name == "main" ? s.cameras[0] : s.cameras[1];
  const Camera& bare = s.cameras[0].name == "main" ? s.cameras[1] : s.cameras[0];
  EXPECT_EQ(c.name, "main");
  EXPECT_TRUE(c.perspective);
  EXPECT_FLOAT_EQ(c.yfovRadians, 0.9f);
  EXPECT_FLOAT_EQ(c.aspectRatio, 1.5f);
  EXPECT_FLOAT_EQ(c.znear, 0.05f);
  EXPECT_FLOAT_EQ(c.zfar, 200.0f);
  EXPECT_EQ(c.sourceNode, mainNode);
  // T(1,2,3) * Ry(90): columns x -> (0,0,-1), y -> (0,1,0), z -> (1,0,0), translation (1,2,3).
  const glm::vec4 wantColumns[4] = {{0, 0, -1, 0}, {0, 1, 0, 0}, {1, 0, 0, 0}, {1, 2, 3, 1}};
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(c.worldFromCamera[i][k], wantColumns[i][k], kEps)
          << "column " << i << " row " << k;
  // It looks down its local -Z, i.e. toward world -X.
  EXPECT_TRUE(near3(glm::vec3(c.worldFromCamera * glm::vec4(0, 0, -1, 0)), {-1, 0, 0}));

  EXPECT_FLOAT_EQ(bare.yfovRadians, 0.5f);
  EXPECT_FLOAT_EQ(bare.aspectRatio, 0.0f);  // unspecified
  EXPECT_FLOAT_EQ(bare.zfar, 0.0f);         // infinite
  EXPECT_EQ(bare.worldFromCamera, glm::mat4(1.0f));
}

// A camera outside glTF's ranges serves no preview: left out, with a warning; the good one stays.
TEST_F(Io, CameraOutsideItsRangesIsLeftOutWithAWarning) {
  GltfBuilder b = makeQuadScene();
  b.json()["cameras"] = {
      {{"type", "perspective"}, {"perspective", {{"yfov", 0.9}, {"znear", 0.0}}}},
      {{"type", "perspective"}, {"perspective", {{"yfov", 4.0}, {"znear", 0.1}}}},
      {{"type", "orthographic"},
       {"orthographic", {{"xmag", 0.0}, {"ymag", 1.0}, {"znear", 0.0}, {"zfar", 10.0}}}},
      {{"type", "perspective"}, {"perspective", {{"yfov", 0.9}, {"znear", 0.1}}}}};
  for (int c = 0; c < 4; ++c) b.addNode({{"camera", c}});
  const Scene s = load(b);
  ASSERT_EQ(s.cameras.size(), 1u);
  EXPECT_FLOAT_EQ(s.cameras[0].znear, 0.1f);
  EXPECT_FLOAT_EQ(s.cameras[0].yfovRadians, 0.9f);
  int warned = 0;
  for (const std::string& w : s.warnings) warned += w.find("left out") != std::string::npos;
  EXPECT_EQ(warned, 3);
}

// ---------------------------------------------------------------------------------------------
// Instancing and texel scale.

TEST_F(Io, OneMeshTwoNodesGivesTwoInstances) {
  GltfBuilder b;
  const int mesh = b.addMesh({makeQuad()}, "quad");
  const int n0 = b.addNode({{"name", "left"}, {"mesh", mesh}});
  const int n1 = b.addNode({{"name", "right"}, {"mesh", mesh}, {"translation", {5, 0, 0}}});
  const Scene s = load(b);
  ASSERT_EQ(s.instances.size(), 2u);
  const PrimitiveInstance& a = s.instances[0];
  const PrimitiveInstance& c = s.instances[1];
  EXPECT_EQ(a.mesh, mesh);
  EXPECT_EQ(c.mesh, mesh);
  EXPECT_EQ(a.primitive, 0);
  EXPECT_EQ(c.primitive, 0);
  EXPECT_EQ(std::set<int>({a.node, c.node}), std::set<int>({n0, n1}));
  EXPECT_NE(a.node, c.node);
  EXPECT_EQ(a.vertexCount, 4u);
  EXPECT_EQ(c.vertexCount, 4u);
  EXPECT_EQ(a.triangleCount, 2u);
  EXPECT_EQ(c.triangleCount, 2u);
  EXPECT_EQ(a.sourceVertexCount, 4u);
  // Disjoint, contiguous ranges covering everything.
  EXPECT_TRUE(a.firstVertex + a.vertexCount <= c.firstVertex ||
              c.firstVertex + c.vertexCount <= a.firstVertex);
  EXPECT_TRUE(a.firstTriangle + a.triangleCount <= c.firstTriangle ||
              c.firstTriangle + c.triangleCount <= a.firstTriangle);
  EXPECT_EQ(s.vertexCount(), 8u);
  EXPECT_EQ(s.triangleCount(), 4u);
  for (std::uint32_t i = 0; i < 2; ++i) {
    const PrimitiveInstance& inst = s.instances[i];
    const float dx = inst.node == n1 ? 5.0f : 0.0f;
    for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
      EXPECT_EQ(s.triangleInstance[t], i);
      for (int k = 0; k < 3; ++k) {
        EXPECT_GE(s.triangles[t][k], inst.firstVertex);
        EXPECT_LT(s.triangles[t][k], inst.firstVertex + inst.vertexCount);
      }
    }
    for (std::uint32_t v = 0; v < 4; ++v)
      EXPECT_TRUE(near3(s.positions[vertexOfSource(s, inst, v)],
                        makeQuad().positions[v] + glm::vec3(dx, 0, 0)));
  }
  EXPECT_EQ(s.surfaceCount, 2u);  // one per placement
}

TEST_F(Io, TexelScaleFromNodeAndMeshExtras) {
  GltfBuilder b;
  const int scaled = b.addMesh({makeQuad()}, "scaled");
  b.json()["meshes"][scaled]["extras"] = {{"lightbake", {{"texelScale", 3.0}}}};
  const int plain = b.addMesh({makeQuad()}, "plain");
  const int inherits = b.addNode({{"name", "inherits"}, {"mesh", scaled}});  // 2 x 3
  const int own = b.addNode({{"name", "own"},
                             {"mesh", plain},
                             {"translation", {0, 1, 0}},
                             {"extras", {{"lightbake", {{"texelScale", 0.5}}}}}});  // 2 x 0.5
  b.addNode({{"name", "parent"},
             {"extras", {{"lightbake", {{"texelScale", 2.0}}}}},
             {"children", {inherits, own}}});
  const int root = b.addNode({{"name", "root"}, {"mesh", plain}, {"translation", {0, 2, 0}}});
  const Scene s = load(b);
  ASSERT_EQ(s.instances.size(), 3u);
  for (const PrimitiveInstance& inst : s.instances) {
    if (inst.node == inherits) {
      EXPECT_FLOAT_EQ(inst.texelScale, 6.0f);
    } else if (inst.node == own) {
      EXPECT_FLOAT_EQ(inst.texelScale, 1.0f);
    } else {
      EXPECT_EQ(inst.node, root);
      EXPECT_FLOAT_EQ(inst.texelScale, 1.0f);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Surfaces.

TEST_F(Io, SurfaceQuadIsOne) {
  const Scene s = load(makeQuadScene());
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.surfaceCount, 1u);
  EXPECT_EQ(s.triangleSurface[0], 0u);
  EXPECT_EQ(s.triangleSurface[1], 0u);
}

TEST_F(Io, SurfaceCubeIsSix) {
  GltfBuilder b;
  const int mesh = b.addMesh({makeCube()}, "cube");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 12u);
  EXPECT_EQ(s.surfaceCount, 6u);
  // makeCube writes each face as triangles 2f and 2f + 1.
  std::set<std::uint32_t> ids;
  for (std::size_t f = 0; f < 6; ++f) {
    EXPECT_EQ(s.triangleSurface[2 * f], s.triangleSurface[2 * f + 1]) << "face " << f;
    ids.insert(s.triangleSurface[2 * f]);
  }
  EXPECT_EQ(ids.size(), 6u);
  EXPECT_EQ(*ids.rbegin(), 5u);  // dense from 0
}

TEST_F(Io, SurfaceDifferentMaterialsSplit) {
  GltfBuilder b;
  const int m0 = b.addMaterial({{"name", "a"}});
  const int m1 = b.addMaterial({{"name", "b"}});
  // The quad's two triangles, one per material; same positions along the diagonal.
  MeshData q = makeQuad();
  MeshData t0 = q, t1 = q;
  t0.indices = {0, 1, 2};
  t0.material = m0;
  t1.indices = {0, 2, 3};
  t1.material = m1;
  const int mesh = b.addMesh({t0, t1}, "split");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.surfaceCount, 2u);
  EXPECT_NE(s.triangleSurface[0], s.triangleSurface[1]);
}

TEST_F(Io, SurfaceTouchingAtVertexSplit) {
  GltfBuilder b;
  MeshData m;  // two +Y triangles sharing only the vertex (1, 0, 0)
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 0, 1}, {2, 0, 0}};
  m.normals.assign(5, glm::vec3(0, 1, 0));
  m.indices = {0, 1, 2, 2, 3, 4};
  const int mesh = b.addMesh({m}, "bow_tie");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_TRUE(near3(faceNormal(s, 0), {0, 1, 0}));
  EXPECT_TRUE(near3(faceNormal(s, 1), {0, 1, 0}));
  EXPECT_EQ(s.surfaceCount, 2u);
  EXPECT_NE(s.triangleSurface[0], s.triangleSurface[1]);
}

TEST_F(Io, SurfaceBentPairSplit) {
  GltfBuilder b;
  const int mesh = b.addMesh({makeBentPair(/*withNormals=*/true)}, "bent");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.vertexCount(), 4u);  // shared vertices, with normals
  EXPECT_EQ(s.surfaceCount, 2u);
  EXPECT_NE(s.triangleSurface[0], s.triangleSurface[1]);
}

TEST_F(Io, SurfaceSplitVerticesStillJoin) {
  GltfBuilder b;
  MeshData m;  // the quad with its diagonal's vertices duplicated, carrying different UVs
  m.positions = {{-0.5f, 0, 0.5f}, {0.5f, 0, 0.5f},  {0.5f, 0, -0.5f},
                 {-0.5f, 0, 0.5f}, {0.5f, 0, -0.5f}, {-0.5f, 0, -0.5f}};
  m.normals.assign(6, glm::vec3(0, 1, 0));
  m.uv0 = {{0, 1}, {0.5f, 1}, {0.5f, 0}, {0.5f, 1}, {1, 0}, {0.5f, 0}};
  m.indices = {0, 1, 2, 3, 4, 5};
  const int mesh = b.addMesh({m}, "split_uv");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.vertexCount(), 6u);
  EXPECT_EQ(s.surfaceCount, 1u);
  EXPECT_EQ(s.triangleSurface[0], s.triangleSurface[1]);
}

// ---------------------------------------------------------------------------------------------
// Container formats.

void expectSameScene(const Scene& a, const Scene& b) {
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.texcoords0, b.texcoords0);
  EXPECT_EQ(a.texcoords1, b.texcoords1);
  EXPECT_EQ(a.sourceVertex, b.sourceVertex);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.triangleMaterial, b.triangleMaterial);
  EXPECT_EQ(a.triangleSurface, b.triangleSurface);
  EXPECT_EQ(a.triangleInstance, b.triangleInstance);
  EXPECT_EQ(a.triangleDegenerate, b.triangleDegenerate);
  EXPECT_EQ(a.surfaceCount, b.surfaceCount);
  ASSERT_EQ(a.materials.size(), b.materials.size());
  for (std::size_t i = 0; i < a.materials.size(); ++i) {
    EXPECT_EQ(a.materials[i].name, b.materials[i].name);
    EXPECT_EQ(a.materials[i].baseColorFactor, b.materials[i].baseColorFactor);
    EXPECT_EQ(a.materials[i].baseColorTexture.image, b.materials[i].baseColorTexture.image);
    EXPECT_EQ(a.materials[i].emission(), b.materials[i].emission());
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (std::size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].width, b.images[i].width);
    EXPECT_EQ(a.images[i].rgba, b.images[i].rgba);
  }
  ASSERT_EQ(a.lights.size(), b.lights.size());
  for (std::size_t i = 0; i < a.lights.size(); ++i) {
    EXPECT_EQ(a.lights[i].position, b.lights[i].position);
    EXPECT_EQ(a.lights[i].intensity, b.lights[i].intensity);
  }
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (std::size_t i = 0; i < a.cameras.size(); ++i)
    EXPECT_EQ(a.cameras[i].worldFromCamera, b.cameras[i].worldFromCamera);
  ASSERT_EQ(a.instances.size(), b.instances.size());
  for (std::size_t i = 0; i < a.instances.size(); ++i) {
    EXPECT_EQ(a.instances[i].node, b.instances[i].node);
    EXPECT_EQ(a.instances[i].firstVertex, b.instances[i].firstVertex);
    EXPECT_EQ(a.instances[i].worldFromLocal, b.instances[i].worldFromLocal);
  }
  EXPECT_EQ(a.warnings.size(), b.warnings.size());
}

TEST_F(Io, GltfBinDataUriAndGlbAgree) {
  GltfBuilder b;
  b.json()["extensionsUsed"] = {"KHR_lights_punctual"};
  b.json()["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"name", "bulb"}, {"type", "point"}, {"intensity", 5.0}}};
  const int image = b.addImage(
      {{"bufferView", addRawView(b, makePng(2, 2, kPixels2x2))}, {"mimeType", "image/png"}});
  const int texture = b.addTexture({{"source", image}});
  const int mat = b.addMaterial(
      {{"name", "tex"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  const int quad = b.addMesh({makeQuad(1.0f, mat)}, "quad");
  const int cube = b.addMesh({makeCube(0.25f, glm::vec3(0, 1, 0))}, "cube");
  const int child = b.addNode({{"mesh", cube}, {"translation", {0, 0, 1}}});
  b.addNode({{"mesh", quad}, {"scale", {2, 1, 2}}, {"children", {child}}});
  b.addNode(
      {{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}, {"translation", {0, 3, 0}}});
  b.json()["cameras"] = {
      {{"type", "perspective"}, {"perspective", {{"yfov", 1.0}, {"znear", 0.1}}}}};
  b.addNode({{"camera", 0}, {"translation", {0, 1, 5}}});

  const Scene bin = load(b, "bin.gltf");
  const Scene uri = load(b, "uri.gltf", /*embed=*/true);
  const Scene glb = load(b, "binary.glb");
  EXPECT_TRUE(fs::exists(dir_ / "bin.bin"));
  EXPECT_FALSE(fs::exists(dir_ / "uri.bin"));
  ASSERT_EQ(bin.triangleCount(), 14u);  // 2 + 12
  ASSERT_EQ(bin.images.size(), 1u);
  EXPECT_EQ(bin.images[0].rgba, kPixels2x2);
  ASSERT_EQ(bin.lights.size(), 1u);
  ASSERT_EQ(bin.cameras.size(), 1u);
  {
    SCOPED_TRACE(".gltf + .bin vs .gltf with data URI");
    expectSameScene(bin, uri);
  }
  {
    SCOPED_TRACE(".gltf + .bin vs .glb");
    expectSameScene(bin, glb);
  }
}

// ---------------------------------------------------------------------------------------------
// OBJ.

TEST_F(Io, ObjConcaveHexagonIsOneSurface) {
  // An L in the plane z = 0, counter-clockwise seen from +Z: the 2 x 2 square minus its 1 x 1
  // upper-right quarter, area 3. (1, 1) is the reflex corner.
  const Scene s = loadObj(
      "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n"
      "g ell\nf 1 2 3 4 5 6\n");
  ASSERT_EQ(s.triangleCount(), 4u);  // n - 2
  EXPECT_EQ(s.surfaceCount, 1u);
  float area = 0;
  for (std::size_t t = 0; t < 4; ++t) {
    EXPECT_EQ(s.triangleSurface[t], 0u);
    EXPECT_EQ(s.triangleDegenerate[t], 0u);
    EXPECT_TRUE(near3(faceNormal(s, t), {0, 0, 1})) << "triangle " << t;
    area += triangleArea(s, t);
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(near3(s.normals[s.triangles[t][k]], {0, 0, 1}));
  }
  // Faces that all face +Z and sum to the polygon's area cannot overlap or leave the L (the
  // missing quarter would add area 1 to a fan through the reflex corner's wrong side).
  EXPECT_NEAR(area, 3.0f, 1e-5f);
  ASSERT_EQ(s.materials.size(), 1u);  // the default
  EXPECT_EQ(s.materials[0].baseColorFactor, glm::vec4(glm::vec3(kDefaultAlbedo), 1.0f));
}

TEST_F(Io, ObjGroupsMaterialsTexcoordsAndNormals) {
  const std::string mtl =
      "newmtl red\nKd 0.8 0.1 0.1\n"
      "newmtl glow\nKd 1 1 1\nKe 4 2 1\n";
  const std::string obj =
      "mtllib scene.mtl\n"
      "v 0 0 0\nv 0 0 1\nv 1 0 1\nv 1 0 0\n"  // floor quad, counter-clockwise from +Y
      "v 0 1 0\nv 1 1 0\nv 0 1 1\n"           // lamp triangle, facing -Y
      "vt 0.1 0.2\nvt 0.3 0.4\nvt 0.5 0.6\nvt 0.7 0.8\n"
      "vn 0 1 0\n"
      "g floor\nusemtl red\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"
      "g lamp\nusemtl glow\nf 5 6 7\n";
  const Scene s = loadObj(obj, "scene.mtl", mtl);
  for (const std::string& w : s.warnings) std::cout << "[  warning ] " << w << "\n";
  ASSERT_EQ(s.triangleCount(), 3u);
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.surfaceCount, 2u);

  const Material* red = materialNamed(s, "red");
  const Material* glow = materialNamed(s, "glow");
  ASSERT_NE(red, nullptr);
  ASSERT_NE(glow, nullptr);
  EXPECT_TRUE(near3(glm::vec3(red->baseColorFactor), {0.8f, 0.1f, 0.1f}));
  EXPECT_EQ(red->emission(), glm::vec3(0.0f));
  // Ke (4, 2, 1): peak 4 goes into the strength, the factor keeps the hue.
  EXPECT_NEAR(glow->emissiveStrength, 4.0f, kEps);
  EXPECT_TRUE(near3(glow->emissiveFactor, {1.0f, 0.5f, 0.25f}));
  EXPECT_TRUE(near3(glow->emission(), {4.0f, 2.0f, 1.0f}));

  for (std::size_t t = 0; t < 3; ++t) {
    const PrimitiveInstance& inst = s.instances[s.triangleInstance[t]];
    const Material& m = s.materials[s.triangleMaterial[t]];
    if (inst.name == "floor") {
      EXPECT_EQ(m.name, "red");
      EXPECT_TRUE(near3(faceNormal(s, t), {0, 1, 0}));
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(near3(s.normals[s.triangles[t][k]], {0, 1, 0}));
    } else {
      EXPECT_EQ(inst.name, "lamp");
      EXPECT_EQ(m.name, "glow");
      // No vn: flat normal cross((1,0,0), (0,0,1)) = (0,-1,0).
      EXPECT_TRUE(near3(faceNormal(s, t), {0, -1, 0}));
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(near3(s.normals[s.triangles[t][k]], {0, -1, 0}));
    }
  }
  // vt (u, v) becomes (u, 1 - v).
  const glm::vec3 corners[4] = {{0, 0, 0}, {0, 0, 1}, {1, 0, 1}, {1, 0, 0}};
  const glm::vec2 uvs[4] = {{0.1f, 0.8f}, {0.3f, 0.6f}, {0.5f, 0.4f}, {0.7f, 0.2f}};
  for (int i = 0; i < 4; ++i) {
    const int v = vertexAt(s, corners[i]);
    ASSERT_GE(v, 0) << "corner " << i;
    EXPECT_TRUE(near2(s.texcoords0[static_cast<std::size_t>(v)], uvs[i], 1e-6f)) << "corner " << i;
  }
  // The lamp has no vt: (0, 0).
  const int lampVertex = vertexAt(s, {0, 1, 1});
  ASSERT_GE(lampVertex, 0);
  EXPECT_EQ(s.texcoords0[static_cast<std::size_t>(lampVertex)], glm::vec2(0.0f));
}

TEST_F(Io, ObjMissingMtlIsAWarning) {
  Scene s;
  ASSERT_NO_THROW(
      s = loadObj("mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paint\nf 1 2 3\n"));
  EXPECT_EQ(s.triangleCount(), 1u);
  EXPECT_FALSE(s.warnings.empty());
  for (const std::string& w : s.warnings) std::cout << "[  warning ] " << w << "\n";
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].baseColorFactor, glm::vec4(glm::vec3(kDefaultAlbedo), 1.0f));
  EXPECT_TRUE(near3(faceNormal(s, 0), {0, 0, 1}));
}

// MTL values outside glTF's ranges were written verbatim into the exported glTF (a validator
// error): they are clamped, with a warning naming the material.
TEST_F(Io, ObjMtlValuesOutOfRangeAreClampedWithAWarning) {
  const Scene s = loadObj("mtllib scene.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl odd\nf 1 2 3\n",
                          "scene.mtl", "newmtl odd\nKd -1 2 0.5\nKe -5 3 -5\nd 1.5\n");
  ASSERT_EQ(s.materials.size(), 1u);
  const Material& m = s.materials[0];
  EXPECT_EQ(m.baseColorFactor, glm::vec4(0.0f, 1.0f, 0.5f, 1.0f));
  EXPECT_EQ(m.alphaMode, AlphaMode::Opaque);
  EXPECT_TRUE(near3(m.emission(), {0, 3, 0}));
  const bool warned = std::any_of(s.warnings.begin(), s.warnings.end(), [](const std::string& w) {
    return w.find("\"odd\"") != std::string::npos && w.find("clamped") != std::string::npos;
  });
  EXPECT_TRUE(warned);
}

// ---------------------------------------------------------------------------------------------
// Bounds, degenerate triangles, summaries.

TEST_F(Io, DegenerateTriangleExcludedFromBounds) {
  GltfBuilder b;
  MeshData m;
  m.positions = {{0, 0, 0},    {0, 0, 1},    {1, 0, 0},      // a real triangle
                 {10, 10, 10}, {10, 10, 10}, {11, 10, 10}};  // two identical corners
  m.normals.assign(6, glm::vec3(0, 1, 0));
  m.indices = {0, 1, 2, 3, 4, 5};
  const int mesh = b.addMesh({m}, "with_degenerate");
  b.addNode({{"mesh", mesh}});
  const Scene s = load(b);
  ASSERT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.triangleDegenerate[0], 0u);
  EXPECT_EQ(s.triangleDegenerate[1], 1u);
  EXPECT_EQ(s.stats.degenerateTriangles, 1u);
  EXPECT_EQ(s.stats.sourceTriangles, 2u);
  glm::vec3 lo, hi;
  s.bounds(lo, hi);
  EXPECT_TRUE(near3(lo, {0, 0, 0}));
  EXPECT_TRUE(near3(hi, {1, 0, 1}));
}

TEST_F(Io, DescribeSceneAndJson) {
  GltfBuilder b;
  b.json()["extensionsUsed"] = {"KHR_lights_punctual"};
  b.json()["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"name", "a"}, {"type", "point"}}, {{"name", "b"}, {"type", "directional"}}};
  const int m0 = b.addMaterial({{"name", "floor"}});
  const int m1 = b.addMaterial({{"name", "box"}, {"emissiveFactor", {1, 0, 0}}});
  const int mesh = b.addMesh({makeQuad(2.0f, m0), makeCube(0.5f, glm::vec3(0, 0.5f, 0), m1)});
  b.addNode({{"name", "stuff"}, {"mesh", mesh}});
  b.addNode({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  b.addNode({{"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
  const Scene s = load(b);

  const std::string text = describeSceneJson(s);
  json j;
  ASSERT_NO_THROW(j = json::parse(text)) << text;
  EXPECT_EQ(j["triangles"].get<int>(), 14);  // 2 + 12
  EXPECT_EQ(j["vertices"].get<int>(), 28);   // 4 + 24
  EXPECT_EQ(j["surfaces"].get<int>(), 7);    // quad + 6 cube faces
  ASSERT_TRUE(j["materials"].is_array());
  ASSERT_EQ(j["materials"].size(), 2u);
  EXPECT_EQ(j["materials"][0]["name"], "floor");
  EXPECT_EQ(j["materials"][0]["triangles"].get<int>(), 2);
  EXPECT_EQ(j["materials"][1]["triangles"].get<int>(), 12);
  ASSERT_TRUE(j["lights"].is_array());
  EXPECT_EQ(j["lights"].size(), 2u);
  EXPECT_EQ(j["cameras"].size(), 0u);
  // Area: quad 2 x 2 = 4, cube 6 x 1 = 6.
  EXPECT_NEAR(j["surfaceAreaSquareMetres"].get<double>(), 10.0, 1e-5);
  // Bounds: quad x, z in [-1, 1] at y = 0; cube y in [0, 1].
  EXPECT_NEAR(j["bounds"]["min"][0].get<double>(), -1.0, 1e-6);
  EXPECT_NEAR(j["bounds"]["max"][1].get<double>(), 1.0, 1e-6);

  const std::string summary = describeScene(s);
  EXPECT_NE(summary.find("14"), std::string::npos) << summary;
  EXPECT_NE(summary.find("floor"), std::string::npos) << summary;
  EXPECT_NE(summary.find("box"), std::string::npos) << summary;
}

// ---------------------------------------------------------------------------------------------
// Real files.

TEST(IoExample, CornellBoxExampleLoads) {
  const fs::path path = sourceDir() / "examples" / "cornell_box.gltf";
  ASSERT_TRUE(fs::exists(path)) << path;
  const Scene s = loadScene(path);
  EXPECT_EQ(s.materials.size(), 4u);
  int emissive = 0;
  for (const Material& m : s.materials) {
    if (m.emission() == glm::vec3(0.0f)) continue;
    ++emissive;
    // (17, 12, 4) / 17 with emissiveStrength 17.
    EXPECT_TRUE(near3(m.emission(), {17, 12, 4}, 1e-4f)) << m.name;
  }
  EXPECT_EQ(emissive, 1);
  EXPECT_EQ(s.cameras.size(), 1u);
  EXPECT_EQ(s.stats.degenerateTriangles, 0u);
  glm::vec3 lo, hi;
  s.bounds(lo, hi);
  // The published box: x 0..556 mm, y 0..548.8 mm, z 0..559.2 mm.
  EXPECT_TRUE(near3(lo, {0, 0, 0}, 1e-3f));
  EXPECT_TRUE(near3(hi - lo, {0.556f, 0.5488f, 0.5592f}, 1e-3f));
}

TEST(IoShared, Zdm2Glb) {
  const fs::path path = sharedScenes() / "zdm2" / "zdm2.glb";
  if (!fs::exists(path)) GTEST_SKIP() << path << " is absent (../shared/scenes not checked out)";
  const Scene s = loadScene(path);
  EXPECT_EQ(s.triangleCount(), 58772u);
  std::cout << "[  info    ] zdm2: " << s.stats.degenerateTriangles << " degenerate triangles, "
            << s.surfaceCount << " surfaces\n";
}

TEST(IoShared, CornellBoxObj) {
  const fs::path path = sharedScenes() / "cornell_box" / "CornellBox-Original.obj";
  if (!fs::exists(path)) GTEST_SKIP() << path << " is absent (../shared/scenes not checked out)";
  const Scene s = loadScene(path);
  EXPECT_EQ(s.triangleCount(), 36u);
  int emissive = 0;
  for (const Material& m : s.materials)
    if (m.emission() != glm::vec3(0.0f)) ++emissive;
  EXPECT_EQ(emissive, 1);
}

}  // namespace
}  // namespace lightbake::test

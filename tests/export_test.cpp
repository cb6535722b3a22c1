// writeGltf: every case builds its input in code, exports it, loads the output again and checks
// the geometry against the known input (triangles matched by their world-space corners), the
// light-map UVs per corner against the ones given, and the output JSON where the case is about
// the document's structure.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/pack.h>
#include <lightbake/scene.h>
#include <lightbake/version.h>

#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Reading the output back as a document.

std::uint32_t le32(const std::vector<std::uint8_t>& bytes, std::size_t offset) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(bytes.at(offset + i)) << (8 * i);
  return v;
}

struct Document {
  json doc;
  std::vector<std::uint8_t> bin;  // buffers[0]
};

// Parses a .glb by hand (checking the container) or a .gltf and its one .bin.
Document readDocument(const fs::path& path) {
  Document out;
  const std::vector<std::uint8_t> bytes = readBytes(path);
  if (path.extension() == ".glb") {
    EXPECT_GE(bytes.size(), 20u);
    if (bytes.size() < 20) return out;
    EXPECT_EQ(le32(bytes, 0), 0x46546C67u) << "glTF magic";
    EXPECT_EQ(le32(bytes, 4), 2u) << "container version";
    EXPECT_EQ(le32(bytes, 8), bytes.size()) << "header length vs file size";
    const std::uint32_t jsonLength = le32(bytes, 12);
    EXPECT_EQ(le32(bytes, 16), 0x4E4F534Au) << "first chunk is JSON";
    EXPECT_EQ(jsonLength % 4, 0u);
    out.doc = json::parse(bytes.begin() + 20, bytes.begin() + 20 + jsonLength);
    const std::size_t binAt = 20 + jsonLength;
    if (binAt + 8 <= bytes.size()) {
      const std::uint32_t binLength = le32(bytes, binAt);
      EXPECT_EQ(le32(bytes, binAt + 4), 0x004E4942u) << "second chunk is BIN";
      EXPECT_EQ(binLength % 4, 0u);
      EXPECT_EQ(binAt + 8 + binLength, bytes.size());
      out.bin.assign(bytes.begin() + static_cast<std::ptrdiff_t>(binAt + 8),
                     bytes.begin() + static_cast<std::ptrdiff_t>(binAt + 8 + binLength));
      EXPECT_FALSE(out.doc["buffers"][0].contains("uri"));
    }
  } else {
    out.doc = json::parse(bytes.begin(), bytes.end());
    if (out.doc.contains("buffers")) {
      EXPECT_EQ(out.doc["buffers"].size(), 1u);
      const std::string uri = out.doc["buffers"][0].value("uri", std::string());
      EXPECT_EQ(uri.rfind("data:", 0), std::string::npos);
      out.bin = readBytes(path.parent_path() / uri);
    }
  }
  if (out.doc.contains("buffers")) {
    EXPECT_EQ(out.doc["buffers"].size(), 1u);
    EXPECT_LE(out.doc["buffers"][0]["byteLength"].get<std::size_t>(), out.bin.size());
  }
  return out;
}

// The bytes of bufferViews[view].
std::vector<std::uint8_t> viewBytes(const Document& d, int view) {
  const json& v = d.doc.at("bufferViews").at(static_cast<std::size_t>(view));
  const std::size_t offset = v.value("byteOffset", std::size_t(0));
  const std::size_t length = v.at("byteLength").get<std::size_t>();
  EXPECT_EQ(v.value("buffer", 0), 0);
  EXPECT_LE(offset + length, d.bin.size());
  if (offset + length > d.bin.size()) return {};
  return std::vector<std::uint8_t>(d.bin.begin() + static_cast<std::ptrdiff_t>(offset),
                                   d.bin.begin() + static_cast<std::ptrdiff_t>(offset + length));
}

const json& primitiveOf(const Document& d, int mesh, int primitive) {
  return d.doc.at("meshes")
      .at(static_cast<std::size_t>(mesh))
      .at("primitives")
      .at(static_cast<std::size_t>(primitive));
}

std::size_t accessorCount(const Document& d, int accessor) {
  return d.doc.at("accessors")
      .at(static_cast<std::size_t>(accessor))
      .at("count")
      .get<std::size_t>();
}

// The elements of accessors[index] of an output document, as raw bytes (byteStride honoured).
std::vector<std::vector<std::uint8_t>> accessorElements(const Document& d, int index) {
  const json& a = d.doc.at("accessors").at(static_cast<std::size_t>(index));
  EXPECT_FALSE(a.contains("sparse")) << "accessors[" << index << "]";
  const int type = a.at("componentType").get<int>();
  const std::size_t component = type == kFloat || type == kUnsignedInt     ? 4
                                : type == kShort || type == kUnsignedShort ? 2
                                                                           : 1;
  const std::string kind = a.at("type").get<std::string>();
  const std::size_t components = kind == "SCALAR" ? 1 : kind == "VEC2" ? 2 : kind == "VEC3" ? 3 : 4;
  const std::size_t size = component * components;
  const json& view = d.doc.at("bufferViews").at(a.at("bufferView").get<std::size_t>());
  const std::size_t stride = view.value("byteStride", size);
  const std::vector<std::uint8_t> bytes = viewBytes(d, a.at("bufferView").get<int>());
  const std::size_t offset = a.value("byteOffset", std::size_t(0));
  std::vector<std::vector<std::uint8_t>> out;
  for (std::size_t i = 0; i < a.at("count").get<std::size_t>(); ++i) {
    const std::size_t at = offset + i * stride;
    EXPECT_LE(at + size, bytes.size()) << "accessors[" << index << "] element " << i;
    if (at + size > bytes.size()) break;
    out.emplace_back(bytes.begin() + static_cast<std::ptrdiff_t>(at),
                     bytes.begin() + static_cast<std::ptrdiff_t>(at + size));
  }
  return out;
}

template <typename T>
T elementAs(const std::vector<std::uint8_t>& element) {
  T value{};
  EXPECT_EQ(element.size(), sizeof(T));
  std::memcpy(&value, element.data(), std::min(sizeof(T), element.size()));
  return value;
}

// ---------------------------------------------------------------------------------------------
// Matching triangles between scenes by their world-space corners.

using Point = std::array<long long, 3>;
using TriangleKey = std::array<Point, 3>;

Point roundPoint(const glm::vec3& p) {
  return {std::llround(p.x * 1e4), std::llround(p.y * 1e4), std::llround(p.z * 1e4)};
}

Point cornerPoint(const Scene& s, std::size_t t, int c) {
  return roundPoint(s.positions[s.triangles[t][c]]);
}

TriangleKey keyOf(const Scene& s, std::size_t t) {
  TriangleKey k = {cornerPoint(s, t, 0), cornerPoint(s, t, 1), cornerPoint(s, t, 2)};
  std::sort(k.begin(), k.end());
  return k;
}

std::map<TriangleKey, std::size_t> indexTriangles(const Scene& s) {
  std::map<TriangleKey, std::size_t> index;
  for (std::size_t t = 0; t < s.triangleCount(); ++t) {
    const bool fresh = index.emplace(keyOf(s, t), t).second;
    EXPECT_TRUE(fresh) << "the test scene has two triangles with the same corners (triangle " << t
                       << ")";
  }
  return index;
}

glm::dvec3 geometricNormal(const Scene& s, std::size_t t) {
  const glm::dvec3 a(s.positions[s.triangles[t][0]]), b(s.positions[s.triangles[t][1]]),
      c(s.positions[s.triangles[t][2]]);
  return glm::cross(b - a, c - a);
}

// The corner of back's triangle t2 at the position of corner c of original's triangle t; -1 when
// none is.
int matchingCorner(const Scene& original, std::size_t t, int c, const Scene& back, std::size_t t2) {
  const Point p = cornerPoint(original, t, c);
  for (int k = 0; k < 3; ++k)
    if (cornerPoint(back, t2, k) == p) return k;
  return -1;
}

// `back` holds the same triangles as `original`, each facing the same way, with the same
// degenerate flags.
void expectSameTriangles(const Scene& original, const Scene& back) {
  ASSERT_EQ(back.triangleCount(), original.triangleCount());
  const auto index = indexTriangles(back);
  for (std::size_t t = 0; t < original.triangleCount(); ++t) {
    auto it = index.find(keyOf(original, t));
    ASSERT_NE(it, index.end()) << "original triangle " << t << " is missing after re-import";
    const std::size_t t2 = it->second;
    EXPECT_EQ(back.triangleDegenerate[t2], original.triangleDegenerate[t]) << "triangle " << t;
    if (original.triangleDegenerate[t]) continue;
    const glm::dvec3 n1 = glm::normalize(geometricNormal(original, t));
    const glm::dvec3 n2 = glm::normalize(geometricNormal(back, t2));
    EXPECT_GT(glm::dot(n1, n2), 0.999) << "triangle " << t << " faces the other way";
  }
}

// Every corner of every non-degenerate triangle of `original` has, in `back`, the light-map UV
// that `uvs` gave it. Also checks the shading normal and TEXCOORD_0 of the corner when
// `attributes`.
void expectUVsMatch(const Scene& original, const LightmapUVs& uvs, const Scene& back,
                    bool attributes = true) {
  ASSERT_EQ(back.texcoords1.size(), back.vertexCount()) << "no TEXCOORD_1 after re-import";
  ASSERT_EQ(back.triangleCount(), original.triangleCount());
  const auto index = indexTriangles(back);
  int mismatches = 0;
  for (std::size_t t = 0; t < original.triangleCount(); ++t) {
    if (original.triangleDegenerate[t]) continue;
    auto it = index.find(keyOf(original, t));
    ASSERT_NE(it, index.end()) << "original triangle " << t << " is missing after re-import";
    for (int c = 0; c < 3; ++c) {
      const int k = matchingCorner(original, t, c, back, it->second);
      ASSERT_GE(k, 0);
      const std::uint32_t v2 = back.triangles[it->second][k];
      const std::uint32_t v1 = original.triangles[t][c];
      const glm::vec2 want = uvs.cornerUVs[3 * t + c];
      const glm::vec2 got = back.texcoords1[v2];
      if (got != want && ++mismatches <= 10)
        ADD_FAILURE() << "triangle " << t << " corner " << c << ": TEXCOORD_1 (" << got.x << ", "
                      << got.y << "), want (" << want.x << ", " << want.y << ")";
      if (!attributes) continue;
      EXPECT_LT(glm::distance(back.normals[v2], original.normals[v1]), 1e-5f)
          << "triangle " << t << " corner " << c << ": shading normal changed";
      EXPECT_EQ(back.texcoords0[v2], original.texcoords0[v1])
          << "triangle " << t << " corner " << c << ": TEXCOORD_0 changed";
    }
  }
  EXPECT_EQ(mismatches, 0);
}

// ---------------------------------------------------------------------------------------------
// Export options and pages.

ExportOptions withUVs(const LightmapUVs& uvs) {
  ExportOptions options;
  options.uvs = &uvs;
  return options;
}

const std::vector<std::uint8_t> kPage0 = solidPng(1, 1, {255, 0, 0, 255});
const std::vector<std::uint8_t> kPage1 = solidPng(2, 1, {0, 255, 0, 255});

// Options that add `uvs` and the two light maps kPage0 and kPage1.
ExportOptions withUVsOnTwoPages(const LightmapUVs& uvs) {
  ExportOptions options = withUVs(uvs);
  options.pagePngs = {kPage0, kPage1};
  return options;
}

// Per-triangle UVs, the triangles on pages 0 and 1 in turn.
LightmapUVs perTriangleUVsOnTwoPages(const Scene& s) {
  LightmapUVs uvs = perTriangleUVs(s);
  for (std::size_t t = 0; t < s.triangleCount(); ++t)
    uvs.trianglePage.push_back(static_cast<int>(t % 2));
  return uvs;
}

// ---------------------------------------------------------------------------------------------

class Export : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(std::string("export_") +
                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }
  // Writes `b` as <dir>/<name> (.glb or .gltf + .bin) and loads it.
  Scene writeAndLoad(const GltfBuilder& b, const std::string& name) {
    b.write(dir_ / name);
    return loadScene(dir_ / name);
  }
  fs::path dir_;
};

std::vector<std::string> tmpFilesIn(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.path().filename().string().find(".tmp") != std::string::npos)
      found.push_back(entry.path().string());
  return found;
}

// ---------------------------------------------------------------------------------------------
// 1. Without UVs the document comes back as it was.

TEST_F(Export, LosslessRoundTripWithoutUVs) {
  GltfBuilder b;
  const int material = b.addMaterial(
      {{"name", "red"},
       {"pbrMetallicRoughness",
        {{"baseColorFactor", {0.8, 0.1, 0.1, 1.0}}, {"metallicFactor", 0.0}}},
       {"extras", {{"author", "tests"}, {"list", {1, 2, 3}}, {"nested", {{"a", true}}}}}});
  const int cube = b.addMesh({makeCube(0.5f, glm::vec3(0.0f), material)}, "cube");
  const int floor = b.addMesh({makeGrid(material)}, "floor");
  b.json()["meshes"][cube]["extras"] = {{"note", "mesh extras"}, {"weight", 0.25}};

  // Animation: a translation over two keyframes, data appended to the builder's buffer.
  std::vector<std::uint8_t>& bin = b.buffer();
  while (bin.size() % 4) bin.push_back(0);
  const std::size_t timesAt = bin.size();
  const float times[2] = {0.0f, 1.5f};
  const float moves[6] = {0, 0, 0, 0, 1, 0};
  bin.insert(bin.end(), reinterpret_cast<const std::uint8_t*>(times),
             reinterpret_cast<const std::uint8_t*>(times) + sizeof times);
  const std::size_t movesAt = bin.size();
  bin.insert(bin.end(), reinterpret_cast<const std::uint8_t*>(moves),
             reinterpret_cast<const std::uint8_t*>(moves) + sizeof moves);
  json& d = b.json();
  const int timesView = static_cast<int>(d["bufferViews"].size());
  d["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", timesAt}, {"byteLength", 8}});
  d["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", movesAt}, {"byteLength", 24}});
  const int timesAccessor = static_cast<int>(d["accessors"].size());
  d["accessors"].push_back({{"bufferView", timesView},
                            {"componentType", kFloat},
                            {"count", 2},
                            {"type", "SCALAR"},
                            {"min", {0.0}},
                            {"max", {1.5}}});
  d["accessors"].push_back(
      {{"bufferView", timesView + 1}, {"componentType", kFloat}, {"count", 2}, {"type", "VEC3"}});
  d["buffers"][0]["byteLength"] = bin.size();

  // Nodes: root (TRS) -> cube (matrix), floor (animated TRS), camera, light.
  const int root =
      b.addNode({{"name", "root"},
                 {"translation", {1.0, 2.0, 3.0}},
                 {"rotation", {0.0, 0.3826834, 0.0, 0.9238795}},
                 {"scale", {2.0, 2.0, 2.0}},
                 {"children", {1, 2, 3, 4}},
                 {"extras", {{"tag", "root"}}},
                 {"extensions", {{"EXT_lightbake_test_unknown", {{"payload", {7, 8}}}}}}});
  b.addNode({{"name", "cube"},
             {"mesh", cube},
             {"matrix", {0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 3, 0.5, 0, 1}},
             {"extras", {{"kind", "matrix node"}}}});
  b.addNode({{"name", "floor"}, {"mesh", floor}, {"translation", {0.0, -1.0, 0.0}}});
  b.addNode({{"name", "eye"}, {"camera", 0}, {"translation", {0.0, 1.0, 5.0}}});
  b.addNode({{"name", "lamp"},
             {"translation", {0.0, 3.0, 0.0}},
             {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  b.setSceneRoots({root});
  d["animations"] = {
      {{"name", "bob"},
       {"channels", {{{"sampler", 0}, {"target", {{"node", 2}, {"path", "translation"}}}}}},
       {"samplers",
        {{{"input", timesAccessor}, {"output", timesAccessor + 1}, {"interpolation", "LINEAR"}}}}}};
  d["cameras"] = {
      {{"name", "cam"},
       {"type", "perspective"},
       {"perspective", {{"yfov", 0.7}, {"znear", 0.05}, {"zfar", 100.0}, {"aspectRatio", 1.5}}}}};
  d["extensions"] = {{"KHR_lights_punctual",
                      {{"lights",
                        {{{"name", "bulb"},
                          {"type", "point"},
                          {"color", {1.0, 0.9, 0.8}},
                          {"intensity", 20.0}}}}}}};
  d["extensionsUsed"] = {"KHR_lights_punctual", "EXT_lightbake_test_unknown"};
  d["extras"] = {{"top", "level"}, {"n", 42}};

  const Scene original = writeAndLoad(b, "in.glb");
  const Document in = readDocument(dir_ / "in.glb");
  writeGltf(original, dir_ / "out.glb");
  const Document out = readDocument(dir_ / "out.glb");

  for (const char* key : {"nodes", "materials", "animations", "cameras", "extensions", "extras",
                          "extensionsUsed", "meshes", "accessors", "scenes", "scene"}) {
    ASSERT_TRUE(in.doc.contains(key)) << key;
    EXPECT_EQ(out.doc.value(key, json()), in.doc[key]) << key << " changed";
  }
  // The animation's keyframes still hold their values.
  const json& timesOut = out.doc["accessors"][timesAccessor];
  const std::vector<std::uint8_t> timesBytes = viewBytes(out, timesOut["bufferView"].get<int>());
  ASSERT_GE(timesBytes.size(), timesOut.value("byteOffset", 0u) + sizeof times);
  EXPECT_EQ(std::memcmp(timesBytes.data() + timesOut.value("byteOffset", 0u), times, sizeof times),
            0);
  const json& movesOut = out.doc["accessors"][timesAccessor + 1];
  const std::vector<std::uint8_t> movesBytes = viewBytes(out, movesOut["bufferView"].get<int>());
  ASSERT_GE(movesBytes.size(), sizeof moves);
  EXPECT_EQ(std::memcmp(movesBytes.data() + movesOut.value("byteOffset", 0u), moves, sizeof moves),
            0);

  const Scene back = loadScene(dir_ / "out.glb");
  ASSERT_EQ(back.triangleCount(), original.triangleCount());
  ASSERT_EQ(back.vertexCount(), original.vertexCount());
  for (std::size_t v = 0; v < original.vertexCount(); ++v)
    ASSERT_EQ(back.positions[v], original.positions[v]) << "vertex " << v;
  expectSameTriangles(original, back);
  EXPECT_TRUE(back.texcoords1.empty());
  ASSERT_EQ(back.cameras.size(), 1u);
  EXPECT_EQ(back.cameras[0].worldFromCamera, original.cameras[0].worldFromCamera);
  ASSERT_EQ(back.lights.size(), 1u);
  EXPECT_EQ(back.lights[0].position, original.lights[0].position);
  EXPECT_EQ(back.lights[0].intensity, 20.0f);
}

// ---------------------------------------------------------------------------------------------
// 2. Smooth UVs: one UV per vertex, so TEXCOORD_1 is added and nothing is duplicated.

TEST_F(Export, SmoothUVsAddTexcoord1WithoutNewVertices) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "grey"}});
  const int mesh = b.addMesh({makeCube(0.5f, glm::vec3(0, 1, 0), material), makeGrid(material)},
                             "two primitives");
  b.addNode({{"mesh", mesh}, {"translation", {0.5, 0.0, -0.25}}, {"scale", {1.0, 2.0, 1.0}}});
  const Scene original = writeAndLoad(b, "in.glb");
  const Document in = readDocument(dir_ / "in.glb");
  const LightmapUVs uvs = smoothUVs(original);
  writeGltf(original, dir_ / "out.glb", withUVs(uvs));

  const Document out = readDocument(dir_ / "out.glb");
  ASSERT_EQ(out.doc["meshes"].size(), 1u);
  ASSERT_EQ(out.doc["meshes"][0]["primitives"].size(), 2u);
  for (int p = 0; p < 2; ++p) {
    const json& pin = primitiveOf(in, 0, p);
    const json& pout = primitiveOf(out, 0, p);
    ASSERT_TRUE(pout["attributes"].contains("TEXCOORD_1")) << "primitive " << p;
    const std::size_t n = accessorCount(in, pin["attributes"]["POSITION"].get<int>());
    EXPECT_EQ(accessorCount(out, pout["attributes"]["POSITION"].get<int>()), n)
        << "primitive " << p;
    EXPECT_EQ(accessorCount(out, pout["attributes"]["TEXCOORD_1"].get<int>()), n);
    EXPECT_EQ(pout["attributes"]["NORMAL"], pin["attributes"]["NORMAL"]);
    EXPECT_EQ(pout["indices"], pin["indices"]);
    EXPECT_EQ(pout["material"], pin["material"]);
  }
  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, uvs, back);
}

// A chart spanning two primitives of two materials (a floor of two quads sharing an edge, each
// primitive with its own vertices there): both primitives get TEXCOORD_1 without new vertices,
// and the corners of the two at the same position read back the same UV.
TEST_F(Export, ChartAcrossTwoMaterialsExportsOneContinuousUVSet) {
  GltfBuilder b;
  const int red = b.addMaterial({{"name", "red"}});
  const int grey = b.addMaterial({{"name", "grey"}});
  MeshData left, right;
  for (MeshData* m : {&left, &right}) {
    const float x = m == &left ? 0.0f : 1.0f;
    m->positions = {{x, 0, 1}, {x + 1, 0, 1}, {x + 1, 0, 0}, {x, 0, 0}};
    m->normals.assign(4, glm::vec3(0, 1, 0));
    m->indices = {0, 1, 2, 0, 2, 3};
    m->material = m == &left ? red : grey;
  }
  b.addNode({{"mesh", b.addMesh({left, right}, "floor")}});
  const Scene original = writeAndLoad(b, "in.glb");
  ASSERT_EQ(original.instances.size(), 2u);
  UnwrapOptions uo;
  uo.texelsPerUnit = 16.0f;
  const Atlas atlas = pack(original, unwrap(original, uo), PackOptions{});
  ASSERT_EQ(atlas.charts.charts.size(), 1u);
  writeGltf(original, dir_ / "out.glb", withUVs(atlas.uvs));
  const Document out = readDocument(dir_ / "out.glb");
  for (int p = 0; p < 2; ++p) {
    const json& prim = primitiveOf(out, 0, p);
    ASSERT_TRUE(prim["attributes"].contains("TEXCOORD_1")) << "primitive " << p;
    EXPECT_EQ(accessorCount(out, prim["attributes"]["TEXCOORD_1"].get<int>()), 4u);
  }
  const Scene back = loadScene(dir_ / "out.glb");
  ASSERT_EQ(back.texcoords1.size(), back.positions.size());
  int shared = 0;
  for (std::uint32_t v = 0; v < back.positions.size(); ++v)
    for (std::uint32_t w = 0; w < back.positions.size(); ++w)
      if (v != w && back.positions[v] == back.positions[w]) {
        EXPECT_EQ(back.texcoords1[v], back.texcoords1[w]) << "vertices " << v << ", " << w;
        ++shared;
      }
  EXPECT_EQ(shared, 4);  // both ends of the shared edge, each seen from both primitives
}

// ---------------------------------------------------------------------------------------------
// 3. Per-triangle UVs: shared vertices are duplicated, once per extra (vertex, UV) pair.

TEST_F(Export, PerTriangleUVsDuplicateSharedVertices) {
  GltfBuilder b;
  const MeshData grid = makeGrid();
  const int mesh = b.addMesh({grid}, "grid");
  b.addNode({{"mesh", mesh}, {"rotation", {0.0, 0.0, 0.258819, 0.9659258}}});
  const Scene original = writeAndLoad(b, "in.glb");
  const Document in = readDocument(dir_ / "in.glb");
  const LightmapUVs uvs = perTriangleUVs(original);
  writeGltf(original, dir_ / "out.glb", withUVs(uvs));

  // Every corner has its own UV: a vertex used by k corners becomes k vertices.
  const std::set<std::uint32_t> used(grid.indices.begin(), grid.indices.end());
  const std::size_t extra = grid.indices.size() - used.size();
  ASSERT_EQ(extra, 15u);
  const Document out = readDocument(dir_ / "out.glb");
  const json& pout = primitiveOf(out, 0, 0);
  const std::size_t n =
      accessorCount(in, primitiveOf(in, 0, 0)["attributes"]["POSITION"].get<int>());
  EXPECT_EQ(accessorCount(out, pout["attributes"]["POSITION"].get<int>()), n + extra);
  EXPECT_EQ(accessorCount(out, pout["attributes"]["NORMAL"].get<int>()), n + extra);
  EXPECT_EQ(accessorCount(out, pout["attributes"]["TEXCOORD_0"].get<int>()), n + extra);
  EXPECT_EQ(accessorCount(out, pout["attributes"]["TEXCOORD_1"].get<int>()), n + extra);
  EXPECT_EQ(accessorCount(out, pout["indices"].get<int>()), grid.indices.size());

  // Each output vertex, the duplicates included, has the NORMAL and TEXCOORD_0 of the input
  // vertex at its (local) position.
  const auto positions = accessorElements(out, pout["attributes"]["POSITION"].get<int>());
  const auto normals = accessorElements(out, pout["attributes"]["NORMAL"].get<int>());
  const auto texcoords = accessorElements(out, pout["attributes"]["TEXCOORD_0"].get<int>());
  ASSERT_EQ(positions.size(), n + extra);
  ASSERT_EQ(normals.size(), n + extra);
  ASSERT_EQ(texcoords.size(), n + extra);
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const glm::vec3 p = elementAs<glm::vec3>(positions[i]);
    const auto j = static_cast<std::size_t>(
        std::find(grid.positions.begin(), grid.positions.end(), p) - grid.positions.begin());
    ASSERT_LT(j, n) << "output vertex " << i << " is at no input position";
    EXPECT_EQ(elementAs<glm::vec3>(normals[i]), grid.normals[j]) << "vertex " << i;
    EXPECT_EQ(elementAs<glm::vec2>(texcoords[i]), grid.uv0[j]) << "vertex " << i;
  }

  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, uvs, back, /*attributes=*/true);  // NORMAL, TEXCOORD_0 carried over
}

// A rebuilt primitive's source accessors (POSITION, NORMAL, TEXCOORD_0, indices) are referenced
// by nothing afterwards: they go, with their buffer views and bytes, and every index that stays
// is renumbered. asset.generator names lightbake, the source's generator kept in extras.
TEST_F(Export, RebuiltPrimitivesLeaveNoUnreferencedAccessors) {
  GltfBuilder b;
  const int mesh = b.addMesh({makeGrid()}, "grid");
  b.addNode({{"mesh", mesh}});
  b.json()["asset"]["generator"] = "Some Modeller 4.2";
  const Scene original = writeAndLoad(b, "in.glb");
  const Document in = readDocument(dir_ / "in.glb");
  ASSERT_EQ(in.doc["accessors"].size(), 4u);
  writeGltf(original, dir_ / "out.glb", withUVs(perTriangleUVs(original)));
  const Document out = readDocument(dir_ / "out.glb");

  // The rebuilt primitive's five accessors and nothing else: 4 gathered or new plus TEXCOORD_1.
  const json& prim = primitiveOf(out, 0, 0);
  std::set<int> referenced{prim["indices"].get<int>()};
  for (const auto& [name, accessor] : prim["attributes"].items())
    referenced.insert(accessor.get<int>());
  EXPECT_EQ(referenced.size(), 5u);
  EXPECT_EQ(out.doc["accessors"].size(), 5u) << "unreferenced accessors left";
  std::set<int> views;
  std::size_t viewBytesTotal = 0;
  for (const json& a : out.doc["accessors"]) views.insert(a["bufferView"].get<int>());
  EXPECT_EQ(out.doc["bufferViews"].size(), views.size()) << "unreferenced buffer views left";
  for (const json& v : out.doc["bufferViews"]) viewBytesTotal += v["byteLength"].get<std::size_t>();
  // Each view at an offset keeping its alignment: at most 15 bytes of padding before it.
  EXPECT_LE(out.bin.size(), viewBytesTotal + 16 * views.size());

  EXPECT_EQ(out.doc["asset"]["generator"], std::string("lightbake ") + kVersion);
  EXPECT_EQ(out.doc["asset"]["extras"]["lightbake"]["sourceGenerator"], "Some Modeller 4.2");
  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);

  // A re-export of lightbake's own file keeps the modeller as the source's generator.
  writeGltf(back, dir_ / "again.glb", withUVs(perTriangleUVs(back)));
  const Document again = readDocument(dir_ / "again.glb");
  EXPECT_EQ(again.doc["asset"]["generator"], std::string("lightbake ") + kVersion);
  EXPECT_EQ(again.doc["asset"]["extras"]["lightbake"]["sourceGenerator"], "Some Modeller 4.2");
}

// A rebuild carries every attribute through the new vertex order, whatever its storage: an
// interleaved view in a second (data URI) buffer, a sparse accessor, normalized bytes with a
// byteStride, and a morph target.
TEST_F(Export, RebuildGathersEveryAttribute) {
  const RichAttributesScene rich = makeRichAttributesScene();
  const MeshData& grid = rich.grid;
  const std::size_t n = grid.positions.size();
  const std::vector<glm::vec2>& uv0 = rich.uv0;
  const auto& colours = rich.colours;
  const std::vector<glm::vec3>& moves = rich.moves;
  const int position = rich.position, colour = rich.colour;
  const Scene original = writeAndLoad(rich.builder, "in.gltf");
  ASSERT_EQ(original.triangleCount(), 8u);
  ASSERT_EQ(original.texcoords0[original.vertexCount() - n + 7], uv0[7])
      << "test scene: the sparse TEXCOORD_0 value";
  const LightmapUVs uvs = perTriangleUVsOnTwoPages(original);
  writeGltf(original, dir_ / "out.glb", withUVsOnTwoPages(uvs));

  const Document out = readDocument(dir_ / "out.glb");
  EXPECT_EQ(out.doc["meshes"][0]["weights"], json({0.5}));
  const json& prims = out.doc["meshes"][0]["primitives"];
  ASSERT_EQ(prims.size(), 2u);
  const std::size_t extra = grid.indices.size() - n;
  for (const json& prim : prims) {
    EXPECT_EQ(prim["attributes"], prims[0]["attributes"]) << "the pages share their vertices";
    const json& attributes = prim["attributes"];
    ASSERT_TRUE(prim.contains("targets") && prim["targets"].size() == 1) << prim.dump();
    for (const char* name : {"POSITION", "NORMAL", "TEXCOORD_0", "COLOR_0", "TEXCOORD_1"})
      EXPECT_EQ(accessorCount(out, attributes[name].get<int>()), n + extra) << name;
    EXPECT_EQ(accessorCount(out, prim["targets"][0]["POSITION"].get<int>()), n + extra);
  }
  const json& colourOut =
      out.doc["accessors"][prims[0]["attributes"]["COLOR_0"].get<std::size_t>()];
  EXPECT_EQ(colourOut["componentType"], kUnsignedByte);
  EXPECT_EQ(colourOut.value("normalized", false), true);
  const json& colourView = out.doc["bufferViews"][colourOut["bufferView"].get<std::size_t>()];
  EXPECT_EQ(colourView.value("byteStride", 3) % 4, 0) << "vertex attributes are 4-byte aligned";

  // Every output vertex carries the attributes of the input vertex at its (local) position.
  const auto outPositions = accessorElements(out, prims[0]["attributes"]["POSITION"].get<int>());
  const auto outNormals = accessorElements(out, prims[0]["attributes"]["NORMAL"].get<int>());
  const auto outUV0 = accessorElements(out, prims[0]["attributes"]["TEXCOORD_0"].get<int>());
  const auto outColours = accessorElements(out, prims[0]["attributes"]["COLOR_0"].get<int>());
  const auto outMoves = accessorElements(out, prims[0]["targets"][0]["POSITION"].get<int>());
  ASSERT_EQ(outPositions.size(), n + extra);
  ASSERT_EQ(outColours.size(), n + extra);
  ASSERT_EQ(outMoves.size(), n + extra);
  for (std::size_t i = 0; i < outPositions.size(); ++i) {
    const glm::vec3 p = elementAs<glm::vec3>(outPositions[i]);
    const auto j = static_cast<std::size_t>(
        std::find(grid.positions.begin(), grid.positions.end(), p) - grid.positions.begin());
    ASSERT_LT(j, n) << "output vertex " << i << " is at no input position";
    EXPECT_EQ(elementAs<glm::vec3>(outNormals[i]), grid.normals[j]) << "vertex " << i;
    EXPECT_EQ(elementAs<glm::vec2>(outUV0[i]), uv0[j]) << "vertex " << i;
    EXPECT_EQ(outColours[i], std::vector<std::uint8_t>(colours[j].begin(), colours[j].begin() + 3))
        << "vertex " << i;
    EXPECT_EQ(elementAs<glm::vec3>(outMoves[i]), moves[j]) << "vertex " << i;
  }
  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, uvs, back);

  // Kept as they are (smooth UVs, one page): the source's own views must still find their data
  // in the one merged buffer.
  const LightmapUVs smooth = smoothUVs(original);
  writeGltf(original, dir_ / "kept.glb", withUVs(smooth));
  const Document kept = readDocument(dir_ / "kept.glb");
  const json& keptPrim = kept.doc["meshes"][0]["primitives"][0];
  EXPECT_EQ(keptPrim["attributes"]["POSITION"], position);
  EXPECT_EQ(keptPrim["attributes"]["COLOR_0"], colour);
  const auto keptColours = accessorElements(kept, colour);
  ASSERT_EQ(keptColours.size(), n);
  for (std::size_t i = 0; i < n; ++i)
    EXPECT_EQ(keptColours[i], std::vector<std::uint8_t>(colours[i].begin(), colours[i].begin() + 3))
        << "vertex " << i;
  const Scene keptBack = loadScene(dir_ / "kept.glb");
  expectSameTriangles(original, keptBack);
  expectUVsMatch(original, smooth, keptBack);
}

// ---------------------------------------------------------------------------------------------
// 4. Pages: a primitive over two pages is split; materials point at their page's light map.

TEST_F(Export, PagesSplitPrimitivesAndAddMozLightmap) {
  GltfBuilder b;
  const int shared = b.addMaterial(
      {{"name", "shared"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.4, 0.6, 1.0}}}}});
  const int solo = b.addMaterial({{"name", "solo"}});
  const int cube = b.addMesh({makeCube(0.5f, glm::vec3(0, 0.5f, 0), shared)}, "cube");
  const int floor = b.addMesh({makeGrid(solo)}, "floor");
  b.json()["meshes"][cube]["primitives"][0]["extras"] = {{"keep", 1}};
  b.addNode({{"mesh", cube}});
  b.addNode({{"mesh", floor}, {"translation", {0.0, -1.0, 0.0}}});
  const Scene original = writeAndLoad(b, "in.glb");

  LightmapUVs uvs = smoothUVs(original);
  std::map<int, std::size_t> trianglesOnPage;  // cube only
  for (std::size_t t = 0; t < original.triangleCount(); ++t) {
    const PrimitiveInstance& inst = original.instances[original.triangleInstance[t]];
    const int page = inst.mesh == cube ? static_cast<int>(t % 2) : 1;
    uvs.trianglePage.push_back(page);
    if (inst.mesh == cube) ++trianglesOnPage[page];
  }
  ExportOptions options = withUVsOnTwoPages(uvs);
  options.lightmapIntensity = 2.5f;
  writeGltf(original, dir_ / "out.glb", options);

  const Document out = readDocument(dir_ / "out.glb");
  const json& doc = out.doc;
  ASSERT_EQ(doc["meshes"].size(), 2u);
  const json& cubePrims = doc["meshes"][cube]["primitives"];
  ASSERT_EQ(cubePrims.size(), 2u);
  std::set<int> pages, materials;
  for (const json& prim : cubePrims) {
    ASSERT_TRUE(prim["extras"].contains("lightbake")) << prim.dump();
    const int page = prim["extras"]["lightbake"]["lightmapPage"].get<int>();
    pages.insert(page);
    EXPECT_EQ(prim["extras"]["keep"], 1) << "the primitive's own extras are kept";
    EXPECT_EQ(accessorCount(out, prim["indices"].get<int>()), 3 * trianglesOnPage[page]);
    materials.insert(prim["material"].get<int>());
  }
  EXPECT_EQ(pages, (std::set<int>{0, 1}));
  EXPECT_EQ(materials.size(), 2u) << "a material on two pages is duplicated";
  ASSERT_EQ(doc["meshes"][floor]["primitives"].size(), 1u);
  EXPECT_EQ(doc["meshes"][floor]["primitives"][0]["extras"]["lightbake"]["lightmapPage"], 1);
  EXPECT_EQ(doc["meshes"][floor]["primitives"][0]["material"], solo) << "used on one page only";
  EXPECT_EQ(doc["materials"].size(), 3u);

  // Every lit material refers to its page's image.
  std::vector<json> lit;
  for (const json& prim : cubePrims) lit.push_back(prim);
  lit.push_back(doc["meshes"][floor]["primitives"][0]);
  for (const json& prim : lit) {
    const int page = prim["extras"]["lightbake"]["lightmapPage"].get<int>();
    const json& material = doc["materials"][prim["material"].get<std::size_t>()];
    ASSERT_TRUE(material.contains("extensions") && material["extensions"].contains("MOZ_lightmap"))
        << material.dump();
    const json& moz = material["extensions"]["MOZ_lightmap"];
    EXPECT_EQ(moz["texCoord"], 1);
    EXPECT_FLOAT_EQ(moz["intensity"].get<float>(), 2.5f);
    const json& texture = doc["textures"][moz["index"].get<std::size_t>()];
    const json& image = doc["images"][texture["source"].get<std::size_t>()];
    EXPECT_EQ(image["mimeType"], "image/png");
    EXPECT_EQ(viewBytes(out, image["bufferView"].get<int>()), page == 0 ? kPage0 : kPage1)
        << "page " << page;
    if (material.value("name", std::string()).rfind("shared", 0) == 0) {
      EXPECT_EQ(material["pbrMetallicRoughness"],
                json({{"baseColorFactor", {0.2, 0.4, 0.6, 1.0}}}));
    }
  }
  const json& used = doc["extensionsUsed"];
  EXPECT_NE(std::find(used.begin(), used.end(), "MOZ_lightmap"), used.end());
  if (doc.contains("extensionsRequired")) {
    const json& required = doc["extensionsRequired"];
    EXPECT_EQ(std::find(required.begin(), required.end(), "MOZ_lightmap"), required.end());
  }

  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, uvs, back);
  for (const std::string& w : back.warnings)
    EXPECT_EQ(w.find("cannot be decoded"), std::string::npos) << w;
  EXPECT_EQ(back.images.size(), 2u);
}

// A primitive whose extras is not an object (glTF allows any JSON value) still exports onto
// pages: the page goes elsewhere, or the export fails with lightbake::Error, never with a JSON
// library exception.
TEST_F(Export, PagesWithNonObjectPrimitiveExtras) {
  GltfBuilder b = makeQuadScene();
  b.json()["meshes"][0]["primitives"][0]["extras"] = "someone else's";
  const Scene original = writeAndLoad(b, "in.glb");
  LightmapUVs uvs = smoothUVs(original);
  uvs.trianglePage = {0, 1};
  try {
    writeGltf(original, dir_ / "out.glb", withUVsOnTwoPages(uvs));
    const Document out = readDocument(dir_ / "out.glb");
    EXPECT_EQ(out.doc["meshes"][0]["primitives"].size(), 2u);
    const Scene back = loadScene(dir_ / "out.glb");
    expectSameTriangles(original, back);
    expectUVsMatch(original, uvs, back);
  } catch (const lightbake::Error& e) {
    std::cout << "[  message ] " << e.what() << "\n";
  } catch (const std::exception& e) {
    ADD_FAILURE() << "writeGltf threw a non-lightbake exception: " << e.what();
  }
}

// Each lit material says how its light map decodes (MOZ_lightmap has no field for it), next to
// the material's own extras; a material whose extras are not an object is left as it was.
TEST_F(Export, LitMaterialsRecordTheLightmapEncoding) {
  GltfBuilder b;
  const int own = b.addMaterial({{"name", "own"}, {"extras", {{"author", "x"}}}});
  const int foreign = b.addMaterial({{"name", "foreign"}, {"extras", "someone else's"}});
  const int a = b.addMesh({makeQuad(1.0f, own)}, "a");
  const int c = b.addMesh({makeQuad(1.0f, foreign)}, "c");
  b.addNode({{"mesh", a}});
  b.addNode({{"mesh", c}, {"translation", {3.0, 0.0, 0.0}}});
  const Scene original = writeAndLoad(b, "in.glb");
  const LightmapUVs uvs = smoothUVs(original);
  ExportOptions options = withUVs(uvs);
  options.pagePngs = {kPage0};
  options.lightmapEncoding.encoding = PngEncoding::Rgbm;
  options.lightmapEncoding.scale = 0.25f;
  options.lightmapIntensity = lightmapIntensity(options.lightmapEncoding);
  writeGltf(original, dir_ / "out.glb", options);

  const json& doc = readDocument(dir_ / "out.glb").doc;
  const json& ownOut = doc["materials"][own];
  EXPECT_EQ(ownOut["extras"]["author"], "x");
  const json& ours = ownOut["extras"]["lightbake"];
  EXPECT_EQ(ours["lightmapEncoding"], "rgbm");
  EXPECT_FLOAT_EQ(ours["lightmapScale"].get<float>(), 0.25f);
  EXPECT_FLOAT_EQ(ours["lightmapRgbmRange"].get<float>(), kRgbmRange);
  EXPECT_NEAR(ownOut["extensions"]["MOZ_lightmap"]["intensity"].get<float>(), 0.25 * 3.14159265,
              1e-5);
  EXPECT_EQ(doc["materials"][foreign]["extras"], "someone else's");
  EXPECT_TRUE(doc["materials"][foreign]["extensions"].contains("MOZ_lightmap"));
}

// ---------------------------------------------------------------------------------------------
// 5. A mesh placed twice gets a copy, so that each placement has its own UVs.

TEST_F(Export, InstancedMeshIsDuplicatedPerPlacement) {
  const Scene original = writeAndLoad(instancedGridScene(), "in.glb");
  ASSERT_EQ(original.instances.size(), 2u);

  // Left: smooth UVs in the lower half; right: one chart per triangle in the upper half.
  const LightmapUVs uvs = splitInstanceUVs(original);
  writeGltf(original, dir_ / "out.glb", withUVs(uvs));

  const Document out = readDocument(dir_ / "out.glb");
  ASSERT_EQ(out.doc["meshes"].size(), 2u);
  const int leftMesh = out.doc["nodes"][0]["mesh"].get<int>();
  const int rightMesh = out.doc["nodes"][1]["mesh"].get<int>();
  EXPECT_NE(leftMesh, rightMesh);
  EXPECT_EQ(out.doc["meshes"][1].value("name", std::string()), "grid");
  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, uvs, back);
}

// ---------------------------------------------------------------------------------------------
// 6. Mirrored placements keep their facing through a rebuild.

TEST_F(Export, NegativeDeterminantKeepsFacing) {
  const Scene original = writeAndLoad(mirroredScene(), "in.glb");
  ASSERT_EQ(original.instances.size(), 3u);
  int flipped = 0;
  for (const PrimitiveInstance& inst : original.instances) flipped += inst.flipsWinding;
  EXPECT_EQ(flipped, 2);
  // The input's triangles face along their shading normals (so "same facing" means something).
  for (std::size_t t = 0; t < original.triangleCount(); ++t) {
    const glm::dvec3 n = geometricNormal(original, t);
    EXPECT_GT(glm::dot(n, glm::dvec3(original.normals[original.triangles[t][0]])), 0.0)
        << "test scene: triangle " << t;
  }

  for (const bool perTriangle : {true, false}) {
    SCOPED_TRACE(perTriangle ? "per-triangle UVs" : "smooth UVs");
    const LightmapUVs uvs = perTriangle ? perTriangleUVs(original) : smoothUVs(original);
    writeGltf(original, dir_ / "out.glb", withUVs(uvs));
    const Scene back = loadScene(dir_ / "out.glb");
    expectSameTriangles(original, back);
    expectUVsMatch(original, uvs, back);
  }
}

// ---------------------------------------------------------------------------------------------
// 7. Strips, fans, non-indexed primitives and primitives without normals survive a rebuild.

TEST_F(Export, StripsFansNonIndexedAndNoNormals) {
  const Scene original = writeAndLoad(stripsAndFansScene(), "in.glb");
  ASSERT_EQ(original.triangleCount(), 4u + 4u + 3u + 2u + 8u);

  const LightmapUVs uvs = perTriangleUVs(original);
  writeGltf(original, dir_ / "out.glb", withUVs(uvs));
  const Document out = readDocument(dir_ / "out.glb");
  for (const json& prim : out.doc["meshes"][0]["primitives"])
    EXPECT_EQ(prim.value("mode", 4), 4) << prim.dump();
  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, uvs, back);
}

// TEXCOORD_n sets must be numbered from 0 without gaps (glTF 2.0, 3.7.2.1; the validator's
// MESH_PRIMITIVE_INDEXED_SEMANTIC_CONTINUITY error): a primitive without TEXCOORD_0 cannot just
// get a TEXCOORD_1.
TEST_F(Export, PrimitiveWithoutTexcoord0KeepsTexcoordSetsContiguous) {
  MeshData bare = makeGrid();
  bare.uv0.clear();
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({bare, makeQuad()}, "no TEXCOORD_0")}});
  const Scene original = writeAndLoad(b, "in.glb");
  for (const bool perTriangle : {false, true}) {
    SCOPED_TRACE(perTriangle ? "per-triangle UVs (rebuilt)" : "smooth UVs (kept)");
    const LightmapUVs uvs = perTriangle ? perTriangleUVs(original) : smoothUVs(original);
    writeGltf(original, dir_ / "out.glb", withUVs(uvs));
    const Document out = readDocument(dir_ / "out.glb");
    for (const json& prim : out.doc["meshes"][0]["primitives"]) {
      ASSERT_TRUE(prim["attributes"].contains("TEXCOORD_1"));
      EXPECT_TRUE(prim["attributes"].contains("TEXCOORD_0"))
          << "TEXCOORD_1 without TEXCOORD_0: " << prim["attributes"].dump();
    }
    const Scene back = loadScene(dir_ / "out.glb");
    expectSameTriangles(original, back);
    expectUVsMatch(original, uvs, back);
  }
}

// ---------------------------------------------------------------------------------------------
// 8. Degenerate triangles are written back, and never make a page of their own.

TEST_F(Export, DegenerateTrianglesAreKept) {
  const Scene original = writeAndLoad(degenerateScene(), "in.glb");
  ASSERT_EQ(original.triangleCount(), 4u);
  ASSERT_EQ(original.stats.degenerateTriangles, 2u);

  writeGltf(original, dir_ / "plain.glb");
  const Scene plain = loadScene(dir_ / "plain.glb");
  expectSameTriangles(original, plain);
  EXPECT_EQ(plain.stats.degenerateTriangles, 2u);

  // Per-triangle UVs; the good triangles on page 0, the degenerate ones on page 1.
  LightmapUVs uvs = perTriangleUVs(original);
  for (std::size_t t = 0; t < original.triangleCount(); ++t)
    uvs.trianglePage.push_back(original.triangleDegenerate[t] ? 1 : 0);
  writeGltf(original, dir_ / "out.glb", withUVsOnTwoPages(uvs));
  const Document out = readDocument(dir_ / "out.glb");
  ASSERT_EQ(out.doc["meshes"][0]["primitives"].size(), 1u) << "no page just for degenerates";
  EXPECT_EQ(out.doc["meshes"][0]["primitives"][0]["extras"]["lightbake"]["lightmapPage"], 0);
  const Scene back = loadScene(dir_ / "out.glb");
  expectSameTriangles(original, back);
  EXPECT_EQ(back.stats.degenerateTriangles, original.stats.degenerateTriangles);
  expectUVsMatch(original, uvs, back);
}

// ---------------------------------------------------------------------------------------------
// 9. .gltf output: a .gltf and a .bin that together stand alone.

TEST_F(Export, GltfOutputIsSelfContained) {
  const std::vector<std::uint8_t> texture = solidPng(2, 2, {10, 20, 30, 255});
  const std::vector<std::uint8_t> glow = solidPng(1, 2, {200, 100, 0, 255});
  const int image = 0, glowImage = 1;  // texturedScene's images
  const Scene original = writeAndLoad(texturedScene(dir_ / "texture.png", texture, glow),
                                      "in.gltf");  // with in.bin beside it
  ASSERT_TRUE(fs::exists(dir_ / "in.bin"));
  ASSERT_EQ(original.images.size(), 2u);
  ASSERT_EQ(original.images[0].width, 2);

  const LightmapUVs uvs = perTriangleUVs(original);
  fs::create_directories(dir_ / "out");
  ExportOptions options;
  options.uvs = &uvs;
  options.pagePngs = {kPage0};
  writeGltf(original, dir_ / "out" / "scene.gltf", options);
  writeGltf(original, dir_ / "out" / "scene.glb", options);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "scene.bin"));
  EXPECT_TRUE(tmpFilesIn(dir_).empty());

  const Document out = readDocument(dir_ / "out" / "scene.gltf");
  EXPECT_EQ(out.doc["buffers"][0]["uri"], "scene.bin");
  EXPECT_EQ(out.doc["buffers"][0]["byteLength"].get<std::size_t>(),
            fs::file_size(dir_ / "out" / "scene.bin"));
  for (const json& img : out.doc["images"]) EXPECT_FALSE(img.contains("uri")) << img.dump();
  EXPECT_EQ(viewBytes(out, out.doc["images"][image]["bufferView"].get<int>()), texture);
  EXPECT_EQ(viewBytes(out, out.doc["images"][glowImage]["bufferView"].get<int>()), glow);
  EXPECT_EQ(out.doc["images"][image]["mimeType"], "image/png");

  // Copied alone (just its two files) into another folder, it loads with its textures.
  fs::create_directories(dir_ / "alone");
  fs::copy_file(dir_ / "out" / "scene.gltf", dir_ / "alone" / "scene.gltf");
  fs::copy_file(dir_ / "out" / "scene.bin", dir_ / "alone" / "scene.bin");
  fs::copy_file(dir_ / "out" / "scene.glb", dir_ / "alone" / "scene.glb");
  for (const char* name : {"scene.gltf", "scene.glb"}) {
    SCOPED_TRACE(name);
    const Scene back = loadScene(dir_ / "alone" / name);
    for (const std::string& w : back.warnings) ADD_FAILURE() << "warning: " << w;
    expectSameTriangles(original, back);
    expectUVsMatch(original, uvs, back);
    ASSERT_EQ(back.images.size(), 3u);
    EXPECT_EQ(back.images[0].width, 2);
    EXPECT_EQ(back.images[0].rgba, original.images[0].rgba);
    EXPECT_EQ(back.images[1].rgba, original.images[1].rgba);
    ASSERT_EQ(back.materials.size(), 1u);
    EXPECT_EQ(back.materials[0].baseColorTexture.image, 0);
    EXPECT_EQ(back.materials[0].emissiveTexture.image, 1);
  }
}

// A texture image that could not be read (missing here; corrupt or not PNG/JPEG likewise) is
// left out of the output with its texture and the material's reference to it, so the output
// stands alone (glTF-Validator: no IO_ERROR); the readable images keep their references,
// renumbered. The import's warning says so.
TEST_F(Export, UnreadableTextureIsLeftOut) {
  const std::vector<std::uint8_t> glow = solidPng(1, 2, {200, 100, 0, 255});
  GltfBuilder b = texturedScene(dir_ / "texture.png", solidPng(2, 2, {10, 20, 30, 255}), glow);
  // An occlusion texture on the same missing image: references in more than one place go.
  b.json()["materials"][0]["occlusionTexture"] = {{"index", 0}, {"strength", 0.5}};
  b.write(dir_ / "in.gltf");
  fs::remove(dir_ / "texture.png");
  const Scene original = loadScene(dir_ / "in.gltf");
  bool warned = false;
  for (const std::string& w : original.warnings)
    warned = warned || (w.find("texture.png") != std::string::npos &&
                        w.find("exported files leave it out") != std::string::npos);
  EXPECT_TRUE(warned) << "no warning names texture.png and says the export leaves it out";

  const LightmapUVs uvs = perTriangleUVs(original);
  ExportOptions options;
  options.uvs = &uvs;
  options.pagePngs = {kPage0};
  for (const char* name : {"out.glb", "out.gltf"}) {
    SCOPED_TRACE(name);
    writeGltf(original, dir_ / name, options);
    const Document out = readDocument(dir_ / name);
    const json& doc = out.doc;
    ASSERT_EQ(doc["images"].size(), 2u) << doc["images"].dump();  // the glow and the light map
    for (const json& image : doc["images"]) EXPECT_FALSE(image.contains("uri")) << image.dump();
    EXPECT_EQ(viewBytes(out, doc["images"][0]["bufferView"].get<int>()), glow);
    ASSERT_EQ(doc["textures"].size(), 2u);
    for (const json& texture : doc["textures"])
      EXPECT_LT(texture["source"].get<std::size_t>(), doc["images"].size());
    for (const json& material : doc["materials"]) {
      EXPECT_FALSE(material["pbrMetallicRoughness"].contains("baseColorTexture"))
          << material.dump();
      EXPECT_FALSE(material.contains("occlusionTexture")) << material.dump();
      EXPECT_EQ(material["emissiveTexture"]["index"], 0) << material.dump();
      if (material.contains("extensions")) {
        EXPECT_EQ(doc["textures"]
                     [material["extensions"]["MOZ_lightmap"]["index"].get<std::size_t>()]["source"],
                  1);
      }
    }
    const Scene back = loadScene(dir_ / name);
    for (const std::string& w : back.warnings) ADD_FAILURE() << "warning: " << w;
    ASSERT_EQ(back.images.size(), 2u);
    EXPECT_EQ(back.images[0].rgba, original.images[1].rgba);
    EXPECT_EQ(back.materials.at(0).baseColorTexture.image, -1);
    EXPECT_EQ(back.materials.at(0).emissiveTexture.image, 0);
    expectSameTriangles(original, back);
  }

  // With no readable image at all, the output has no images or textures arrays (glTF wants
  // them non-empty when present).
  GltfBuilder lone = texturedScene(dir_ / "texture.png", solidPng(2, 2, {1, 2, 3, 255}), glow);
  lone.json()["images"].erase(1);
  lone.json()["textures"].erase(1);
  lone.json()["materials"][0].erase("emissiveTexture");
  lone.write(dir_ / "lone.gltf");
  fs::remove(dir_ / "texture.png");
  writeGltf(loadScene(dir_ / "lone.gltf"), dir_ / "lone_out.glb");
  const json doc = readDocument(dir_ / "lone_out.glb").doc;
  EXPECT_FALSE(doc.contains("images")) << doc.dump();
  EXPECT_FALSE(doc.contains("textures")) << doc.dump();
  EXPECT_FALSE(doc["materials"][0]["pbrMetallicRoughness"].contains("baseColorTexture"));
}

// The .bin's name is written as a URI reference, so a file name that holds URI syntax ('%',
// '#', ' ') still names its .bin.
TEST_F(Export, GltfOutputNameNeedingUriEscapes) {
  const Scene scene = writeAndLoad(makeQuadScene(), "in.glb");
  for (const char* name : {"my scene.gltf", "a%20b.gltf", "100%.gltf", "take#2.gltf"}) {
    SCOPED_TRACE(name);
    try {
      writeGltf(scene, dir_ / name);
      const Scene back = loadScene(dir_ / name);
      expectSameTriangles(scene, back);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 10. Writes are atomic.

TEST_F(Export, MissingFolderThrowsAndCreatesNothing) {
  const Scene scene = writeAndLoad(makeQuadScene(), "in.glb");
  for (const char* name : {"out.glb", "out.gltf"}) {
    EXPECT_THROW(writeGltf(scene, dir_ / "missing" / name), lightbake::Error) << name;
    EXPECT_FALSE(fs::exists(dir_ / "missing"));
  }
  EXPECT_THROW(writeGltf(scene, dir_ / "out.txt"), lightbake::Error);
  EXPECT_THROW(writeGltf(scene, dir_ / "out"), lightbake::Error);
  // A Scene that loadScene did not make has no document to write back: the caller's bug.
  EXPECT_THROW(writeGltf(Scene{}, dir_ / "empty.glb"), lightbake::CheckFailure);
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(dir_)) left.push_back(entry.path().filename());
  EXPECT_EQ(left, std::vector<std::string>{"in.glb"});
}

TEST_F(Export, SecondWriteReplacesTheFirstCompletely) {
  GltfBuilder big;
  big.addNode({{"mesh", big.addMesh({makeCube(), makeGrid()}, "big")}});
  const Scene bigScene = writeAndLoad(big, "big.glb");
  const Scene small = writeAndLoad(makeQuadScene(), "small.glb");
  const LightmapUVs uvs = perTriangleUVs(bigScene);
  ExportOptions options;
  options.uvs = &uvs;
  options.pagePngs = {solidPng(64, 64, {1, 2, 3, 255})};
  for (const char* name : {"out.glb", "out.gltf"}) {
    SCOPED_TRACE(name);
    const fs::path path = dir_ / name;
    fs::path ref = dir_ / (std::string("ref") + path.extension().string());
    writeGltf(bigScene, path, options);
    const auto bigSize = fs::file_size(path);
    writeGltf(small, path);
    writeGltf(small, ref);
    EXPECT_LT(fs::file_size(path), bigSize);
    if (path.extension() == ".glb") {
      EXPECT_EQ(readBytes(path), readBytes(ref)) << "not the same bytes as a fresh write";
    } else {
      // The same document but for the .bin's name, and the same .bin.
      Document now = readDocument(path), fresh = readDocument(ref);
      EXPECT_EQ(now.doc["buffers"][0]["uri"], "out.bin");
      now.doc["buffers"][0].erase("uri");
      fresh.doc["buffers"][0].erase("uri");
      EXPECT_EQ(now.doc, fresh.doc) << "not the same document as a fresh write";
      EXPECT_EQ(now.bin, fresh.bin) << "not the same .bin as a fresh write";
    }
    readDocument(path);
    const Scene back = loadScene(path);
    expectSameTriangles(small, back);
    EXPECT_TRUE(back.texcoords1.empty());
  }
  EXPECT_TRUE(tmpFilesIn(dir_).empty());
}

TEST_F(Export, FailedWriteLeavesNoTemporaries) {
  const Scene scene = writeAndLoad(makeQuadScene(), "in.glb");
  // The target is a folder: the final rename fails.
  fs::create_directories(dir_ / "taken.glb");
  EXPECT_THROW(writeGltf(scene, dir_ / "taken.glb"), lightbake::Error);
  EXPECT_TRUE(fs::is_directory(dir_ / "taken.glb"));
  EXPECT_TRUE(tmpFilesIn(dir_).empty()) << tmpFilesIn(dir_).front();
}

// A .gltf whose .bin cannot be put in place must not appear without it (or point at an old one).
TEST_F(Export, FailedGltfWriteLeavesNoGltfWithoutItsBin) {
  const Scene scene = writeAndLoad(makeQuadScene(), "in.glb");
  fs::create_directories(dir_ / "taken.bin");  // the .bin's place is a folder
  EXPECT_THROW(writeGltf(scene, dir_ / "taken.gltf"), lightbake::Error);
  EXPECT_FALSE(fs::exists(dir_ / "taken.gltf"))
      << "taken.gltf was put in place although its buffer taken.bin could not be";
  const auto tmp = tmpFilesIn(dir_);
  EXPECT_TRUE(tmp.empty()) << tmp.front();
}

// ---------------------------------------------------------------------------------------------
// 11. OBJ input exports to glTF.

TEST_F(Export, ObjExportsToGlb) {
  writeTwoMaterialObj(dir_ / "two.obj");
  const Scene original = loadScene(dir_ / "two.obj");
  ASSERT_EQ(original.triangleCount(), 5u);
  ASSERT_EQ(original.materials.size(), 2u);

  writeGltf(original, dir_ / "plain.glb");
  const LightmapUVs uvs = perTriangleUVs(original);
  writeGltf(original, dir_ / "uvs.glb", withUVs(uvs));
  for (const char* name : {"plain.glb", "uvs.glb"}) {
    SCOPED_TRACE(name);
    const Scene back = loadScene(dir_ / name);
    expectSameTriangles(original, back);
    ASSERT_EQ(back.materials.size(), 2u);
    EXPECT_EQ(back.materials[0].name, "red");
    EXPECT_EQ(back.materials[1].name, "blue");
    EXPECT_EQ(back.materials[0].baseColorFactor, glm::vec4(0.8f, 0.1f, 0.1f, 1.0f));
    EXPECT_EQ(back.materials[1].baseColorFactor, glm::vec4(0.1f, 0.2f, 0.9f, 1.0f));
    for (std::size_t t = 0; t < original.triangleCount(); ++t) {
      const auto index = indexTriangles(back);
      const std::size_t t2 = index.at(keyOf(original, t));
      EXPECT_EQ(back.materials[back.triangleMaterial[t2]].name,
                original.materials[original.triangleMaterial[t]].name);
    }
    if (std::string(name) == "uvs.glb") expectUVsMatch(original, uvs, back);
  }

  // With pages and light maps.
  const LightmapUVs paged = perTriangleUVsOnTwoPages(original);
  writeGltf(original, dir_ / "paged.glb", withUVsOnTwoPages(paged));
  const Scene back = loadScene(dir_ / "paged.glb");
  expectSameTriangles(original, back);
  expectUVsMatch(original, paged, back);
  const Document out = readDocument(dir_ / "paged.glb");
  for (const json& mesh : out.doc["meshes"])
    for (const json& prim : mesh["primitives"]) {
      const json& material = out.doc["materials"][prim["material"].get<std::size_t>()];
      EXPECT_TRUE(material["extensions"].contains("MOZ_lightmap")) << material.dump();
    }
}

// ---------------------------------------------------------------------------------------------
// Outputs that are inputs, and sets of files that appear together or not at all.

// Writing a scene over the files it was read from (the .gltf itself, its .bin, an image it names,
// also through another spelling of the path) is refused before anything is written.
TEST_F(Export, RefusesToOverwriteItsInputs) {
  const std::vector<std::uint8_t> texture = solidPng(2, 2, {10, 20, 30, 255});
  const std::vector<std::uint8_t> glow = solidPng(1, 2, {200, 100, 0, 255});
  const Scene scene = writeAndLoad(texturedScene(dir_ / "texture.png", texture, glow), "in.gltf");
  const std::vector<std::uint8_t> gltf = readBytes(dir_ / "in.gltf"),
                                  bin = readBytes(dir_ / "in.bin");
  EXPECT_THROW(writeGltf(scene, dir_ / "in.gltf"), Error);
  EXPECT_THROW(writeGltf(scene, dir_ / "." / "in.gltf"), Error);
  fs::create_directory(dir_ / "sub");
  EXPECT_THROW(writeGltf(scene, dir_ / "sub" / ".." / "in.gltf"), Error);
  try {
    writeGltf(scene, dir_ / "in.gltf");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("in.gltf"), std::string::npos) << e.what();
  }
  EXPECT_EQ(readBytes(dir_ / "in.gltf"), gltf);
  EXPECT_EQ(readBytes(dir_ / "in.bin"), bin);
  // A .gltf of another name whose .bin would replace the input's buffer.
  fs::rename(dir_ / "in.gltf", dir_ / "moved.gltf");
  const Scene moved = loadScene(dir_ / "moved.gltf");  // still reads in.bin
  EXPECT_THROW(writeGltf(moved, dir_ / "in.gltf"), Error);
  EXPECT_EQ(readBytes(dir_ / "in.bin"), bin);
  EXPECT_FALSE(fs::exists(dir_ / "in.gltf"));
  const std::vector<fs::path> inputs = sceneInputFiles(moved);
  for (const char* name : {"moved.gltf", "in.bin", "texture.png"})
    EXPECT_TRUE(std::any_of(inputs.begin(), inputs.end(), [&](const fs::path& p) {
      return p.filename() == name;
    })) << name;
  EXPECT_THROW(checkNotOverwritingInputs(moved, {dir_ / "texture.png"}), Error);
  EXPECT_NO_THROW(checkNotOverwritingInputs(moved, {dir_ / "other.glb"}));
  EXPECT_NO_THROW(writeGltf(moved, dir_ / "other.glb"));
  EXPECT_TRUE(tmpFilesIn(dir_).empty());
}

// A path of the set that is a folder fails the whole set before any file is written.
TEST_F(Export, FileSetWithAFolderInTheWayWritesNothing) {
  fs::create_directory(dir_ / "report.json");
  writeBytes(dir_ / "page.exr", {1, 2, 3});
  const std::vector<PendingFile> files{
      {dir_ / "scene.glb", {4, 5}}, {dir_ / "page.exr", {6, 7}}, {dir_ / "report.json", {8}}};
  try {
    writeFilesAtomic(files);
    ADD_FAILURE() << "a folder in the way did not fail the set";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("report.json"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "scene.glb"));
  EXPECT_EQ(readBytes(dir_ / "page.exr"), (std::vector<std::uint8_t>{1, 2, 3}));
  EXPECT_TRUE(fs::is_directory(dir_ / "report.json"));
  EXPECT_TRUE(tmpFilesIn(dir_).empty());
  // Without it, the set replaces the old file and leaves no backup or temporary.
  fs::remove(dir_ / "report.json");
  writeFilesAtomic(files);
  EXPECT_EQ(readBytes(dir_ / "page.exr"), (std::vector<std::uint8_t>{6, 7}));
  EXPECT_EQ(readBytes(dir_ / "report.json"), (std::vector<std::uint8_t>{8}));
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 3);
}

}  // namespace
}  // namespace lightbake::test

namespace lightbake::test {
namespace {

// --double-sided both: the back side of a double-sided quad is written as a second primitive of
// its mesh, facing the other way (reversed winding, negated normals), and both primitives get
// single-sided materials, each with its own TEXCOORD_1.
TEST_F(Export, BackSideIsASecondBackFacingPrimitive) {
  GltfBuilder b;
  MeshData quad = makeQuad(2.0f);
  quad.material = b.addMaterial({{"name", "paper"}, {"doubleSided", true}});
  b.addNode({{"mesh", b.addMesh({quad})}, {"name", "sheet"}});
  Scene scene = loadBuilt(b, "export_back_side");
  ASSERT_EQ(splitDoubleSided(scene), 1u);
  const Atlas atlas = unwrapAndPack(scene, UnwrapOptions{}, PackOptions{});
  ExportOptions options;
  options.uvs = &atlas.uvs;
  options.pagePngs.assign(atlas.pages.size(), solidPng(4, 4, {255, 255, 255, 255}));
  writeGltf(scene, dir_ / "sheet.glb", options);
  const Scene back = loadScene(dir_ / "sheet.glb");
  ASSERT_EQ(back.instances.size(), 2u);
  for (std::uint32_t i = 0; i < 2; ++i) {
    const PrimitiveInstance& inst = back.instances[i];
    ASSERT_EQ(inst.triangleCount, 2u);
    const std::uint32_t t = inst.firstTriangle;
    const glm::dvec3 face = glm::cross(corner(back, t, 1) - corner(back, t, 0),
                                       corner(back, t, 2) - corner(back, t, 0));
    const double facing = i == 0 ? 1.0 : -1.0;  // the front faces +Y, its back -Y
    EXPECT_GT(face.y * facing, 0.0) << "instance " << i;
    for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v)
      EXPECT_NEAR(back.normals[v].y, facing, 1e-6);
    const Material& m = back.materials[back.triangleMaterial[t]];
    EXPECT_FALSE(m.doubleSided) << m.name;
    EXPECT_GE(m.lightmapTexture.image, 0) << m.name;
  }
  EXPECT_EQ(back.texcoords1.size(), back.positions.size()) << "both sides have light-map UVs";
}

}  // namespace
}  // namespace lightbake::test

// loadScene on broken input: every case builds a small valid file, checks that it loads (the
// control), breaks exactly one thing and expects a lightbake::Error that names the file and the
// problem. Two cases at the end are recoverable problems that must load with a warning.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lightbake/bake.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/scene.h>

#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Each needle is one or more alternatives separated by '|'; it matches when the message contains
// any of them, case-insensitively.
bool matches(const std::string& message, const std::string& needle) {
  const std::string m = lower(message);
  std::stringstream alternatives(needle);
  std::string alt;
  while (std::getline(alternatives, alt, '|')) {
    if (!alt.empty() && m.find(lower(alt)) != std::string::npos) return true;
  }
  return false;
}

// Expects loadScene(path) to throw lightbake::Error whose message contains path's file name and
// every needle (see matches()). Prints the message.
void expectLoadError(const fs::path& path, std::initializer_list<std::string> needles,
                     const char* file = __builtin_FILE(), int line = __builtin_LINE()) {
  try {
    Scene scene = loadScene(path);
    ADD_FAILURE_AT(file, line) << "loadScene(" << path.filename()
                               << ") succeeded; expected lightbake::Error ("
                               << scene.triangleCount() << " triangles, " << scene.warnings.size()
                               << " warnings)";
  } catch (const lightbake::Error& e) {
    const std::string message = e.what();
    std::cout << "[  message ] " << message << "\n";
    if (!matches(message, path.filename().string())) {
      ADD_FAILURE_AT(file, line) << "message does not name the file " << path.filename() << ": "
                                 << message;
    }
    for (const std::string& needle : needles) {
      if (!matches(message, needle)) {
        ADD_FAILURE_AT(file, line) << "message lacks \"" << needle << "\": " << message;
      }
    }
  } catch (const std::exception& e) {
    ADD_FAILURE_AT(file, line) << "loadScene(" << path.filename()
                               << ") threw a non-lightbake exception: " << e.what();
  } catch (...) {
    ADD_FAILURE_AT(file, line) << "loadScene(" << path.filename()
                               << ") threw something that is not a std::exception";
  }
}

// Expects loadScene(path) to succeed; returns the scene (empty on failure).
Scene expectLoads(const fs::path& path, const char* file = __builtin_FILE(),
                  int line = __builtin_LINE()) {
  try {
    return loadScene(path);
  } catch (const std::exception& e) {
    ADD_FAILURE_AT(file, line) << "control file " << path.filename()
                               << " failed to load: " << e.what();
  } catch (...) {
    ADD_FAILURE_AT(file, line) << "control file " << path.filename()
                               << " threw something that is not a std::exception";
  }
  return Scene{};
}

// Writes by extension: .glb as GLB, .gltf with an external .bin (or a data URI when `embed`).
fs::path write(const GltfBuilder& b, const fs::path& path, bool embed = false) {
  b.write(path, embed);
  return path;
}

// Writes `b` unchanged as <dir>/control.<ext> and checks it loads, so that the case's failure is
// due to the one thing it breaks.
void expectControlLoads(const GltfBuilder& b, const fs::path& dir, const std::string& ext = ".gltf",
                        bool embed = false, const char* file = __builtin_FILE(),
                        int line = __builtin_LINE()) {
  Scene s = expectLoads(write(b, dir / ("control" + ext), embed), file, line);
  if (s.triangleCount() == 0) {
    ADD_FAILURE_AT(file, line) << "control file loaded with no triangles";
  }
}

// A quad scene whose material has a base-colour texture with image `uri` (a file in `dir`).
GltfBuilder makeTexturedQuadScene(const std::string& uri) {
  GltfBuilder b;
  int image = b.addImage({{"uri", uri}});
  int texture = b.addTexture({{"source", image}});
  int material = b.addMaterial({{"name", "textured"},
                                {"pbrMetallicRoughness",
                                 {{"baseColorFactor", {0.5, 0.25, 0.125, 1.0}},
                                  {"baseColorTexture", {{"index", texture}}}}}});
  int mesh = b.addMesh({makeQuad(1.0f, material)}, "quad");
  b.addNode({{"mesh", mesh}});
  return b;
}

// 4096 bytes of noise from a linear congruential generator started at `seed`.
std::vector<uint8_t> noise(uint32_t seed) {
  std::vector<uint8_t> bytes(4096);
  uint32_t x = seed;
  for (uint8_t& v : bytes) v = static_cast<uint8_t>((x = x * 1664525u + 1013904223u) >> 24);
  return bytes;
}

// Patches a little-endian uint32 into a byte array.
void put32(std::vector<uint8_t>& bytes, size_t offset, uint32_t v) {
  for (int i = 0; i < 4; ++i) bytes.at(offset + i) = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t get32(const std::vector<uint8_t>& bytes, size_t offset) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(bytes.at(offset + i)) << (8 * i);
  return v;
}

// The JSON-text of `b` with `extras` = `open` x depth followed by `close` x depth, built as text
// (nlohmann's own dump would recurse that deep).
std::string withDeepExtras(const GltfBuilder& b, const fs::path& path, const std::string& open,
                           const std::string& innermost, const std::string& close, int depth) {
  std::string text = b.finalDocument(path, true, false).dump();
  const size_t end = text.rfind('}');
  std::string deep;
  deep.reserve((open.size() + close.size()) * depth + innermost.size() + 16);
  deep += ",\"extras\":";
  for (int i = 0; i < depth; ++i) deep += open;
  deep += innermost;
  for (int i = 0; i < depth; ++i) deep += close;
  text.insert(end, deep);
  return text;
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }

  // The bytes of the quad scene as a .glb, after checking that they load unchanged.
  std::vector<uint8_t> controlGlbBytes(const char* file = __builtin_FILE(),
                                       int line = __builtin_LINE()) {
    expectControlLoads(makeQuadScene(), dir_, ".glb", false, file, line);
    return readBytes(dir_ / "control.glb");
  }

  // The quad scene, with its buffer also written to <dir>/outside.bin, for a model in
  // `modelDir` (created) to reach out of its folder for.
  GltfBuilder quadSceneWithOutsideBin(const fs::path& modelDir) {
    fs::create_directories(modelDir);
    GltfBuilder b = makeQuadScene();
    writeBytes(dir_ / "outside.bin", b.bin);
    return b;
  }

  // Loads `path` in a child process (see loadInChild below), which must not crash.
  void expectChildLoadSurvives(const fs::path& path);

  fs::path dir_;
};

// Words that say "this index refers to nothing".
const std::string kDangling =
    "range|bound|invalid|exist|missing|refer|dangling|out of|no such|not found|index";
// Words that say "this does not fit in what holds it".
const std::string kTooLong =
    "range|bound|exceed|beyond|outside|overflow|past|fit|larger|too long|too large|too big|"
    "short|truncat|end of";
// Words that say "the file ends early / a chunk is wrong".
const std::string kTruncated =
    "truncat|chunk|length|short|end of file|eof|size|bytes|exceed|beyond|past";
const std::string kNoTriangles = "triangle|geometry|empty|nothing|no mesh|degenerate";
const std::string kNonFinite = "nan|finite|inf";
const std::string kOutside = "outside|absolute|escape|refus|not allowed|forbidden|parent";

// ---------------------------------------------------------------------------------------------
// Controls: valid files load, so the cases below can fail.

TEST_F(BadInput, ControlGltfLoads) {
  GltfBuilder b = makeQuadScene();
  Scene s = expectLoads(write(b, dir_ / "quad.gltf"));
  EXPECT_EQ(s.triangleCount(), 2u);
  EXPECT_EQ(s.vertexCount(), 4u);
  EXPECT_TRUE(s.warnings.empty());
}

TEST_F(BadInput, ControlEmbeddedGltfLoads) {
  GltfBuilder b = makeQuadScene();
  Scene s = expectLoads(write(b, dir_ / "quad_embedded.gltf", true));
  EXPECT_EQ(s.triangleCount(), 2u);
  EXPECT_FALSE(fs::exists(dir_ / "quad_embedded.bin"));
}

TEST_F(BadInput, ControlGlbLoads) {
  GltfBuilder b = makeQuadScene();
  Scene s = expectLoads(write(b, dir_ / "quad.glb"));
  EXPECT_EQ(s.triangleCount(), 2u);
}

TEST_F(BadInput, ControlCubeLoads) {
  GltfBuilder b;
  int mesh = b.addMesh({makeCube()}, "cube");
  b.addNode({{"mesh", mesh}, {"translation", {1.0, 2.0, 3.0}}});
  Scene s = expectLoads(write(b, dir_ / "cube.glb"));
  EXPECT_EQ(s.triangleCount(), 12u);
  EXPECT_EQ(s.stats.degenerateTriangles, 0u);
}

TEST_F(BadInput, ControlTexturedLoads) {
  writeBytes(dir_ / "white.png", kPng1x1);
  GltfBuilder b = makeTexturedQuadScene("white.png");
  Scene s = expectLoads(write(b, dir_ / "textured.gltf"));
  EXPECT_EQ(s.triangleCount(), 2u);
  EXPECT_TRUE(s.warnings.empty());
}

TEST_F(BadInput, ControlObjLoads) {
  writeText(dir_ / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  Scene s = expectLoads(dir_ / "quad.obj");
  EXPECT_EQ(s.triangleCount(), 2u);
}

// ---------------------------------------------------------------------------------------------
// Files that are not there or not models.

TEST_F(BadInput, MissingGltfFile) {
  expectLoadError(dir_ / "nonexistent.gltf", {"no such|not found|exist|open|missing|read"});
}

TEST_F(BadInput, MissingGlbFile) {
  expectLoadError(dir_ / "nonexistent.glb", {"no such|not found|exist|open|missing|read"});
}

TEST_F(BadInput, MissingObjFile) {
  expectLoadError(dir_ / "nonexistent.obj", {"no such|not found|exist|open|missing|read"});
}

TEST_F(BadInput, TextFileIsNotAModel) {
  writeText(dir_ / "notes.txt", "These are not the triangles you are looking for.\n");
  expectLoadError(dir_ / "notes.txt", {"not a|format|extension|unsupported|recogni|unknown|type"});
}

TEST_F(BadInput, RandomBytesUnknownExtension) {
  writeBytes(dir_ / "noise.dat", noise(12345));
  expectLoadError(dir_ / "noise.dat", {"not a|format|extension|unsupported|recogni|unknown|type"});
}

TEST_F(BadInput, RandomBytesAsGltf) {
  std::vector<uint8_t> bytes = noise(777);
  bytes[0] = 0x01;  // not '{', not "glTF"
  writeBytes(dir_ / "noise.gltf", bytes);
  expectLoadError(dir_ / "noise.gltf", {"json|parse|syntax|format"});
}

TEST_F(BadInput, RandomBytesAsGlb) {
  std::vector<uint8_t> bytes = noise(4242);
  bytes[0] = 0x01;  // not "glTF"
  writeBytes(dir_ / "noise.glb", bytes);
  expectLoadError(dir_ / "noise.glb", {"glb|magic|header|json|format"});
}

TEST_F(BadInput, EmptyGltfFile) {
  writeText(dir_ / "empty.gltf", "");
  expectLoadError(dir_ / "empty.gltf", {"json|parse|syntax|empty"});
}

// ---------------------------------------------------------------------------------------------
// GLB container.

TEST_F(BadInput, GlbTruncatedInBinChunk) {
  std::vector<uint8_t> bytes = controlGlbBytes();
  const size_t binChunk = 12 + 8 + get32(bytes, 12);
  ASSERT_LT(binChunk + 8, bytes.size());
  const size_t binLength = get32(bytes, binChunk);
  bytes.resize(binChunk + 8 + binLength / 2);
  writeBytes(dir_ / "truncated.glb", bytes);
  expectLoadError(dir_ / "truncated.glb", {kTruncated});
}

TEST_F(BadInput, GlbBinChunkLengthBeyondFile) {
  std::vector<uint8_t> bytes = controlGlbBytes();
  const size_t binChunk = 12 + 8 + get32(bytes, 12);
  put32(bytes, binChunk, get32(bytes, binChunk) + 4096);
  writeBytes(dir_ / "long_bin_chunk.glb", bytes);
  expectLoadError(dir_ / "long_bin_chunk.glb", {kTruncated});
}

TEST_F(BadInput, GlbJsonChunkLengthBeyondFile) {
  std::vector<uint8_t> bytes = controlGlbBytes();
  put32(bytes, 12, 0xFFFFFFF0u);
  writeBytes(dir_ / "long_json_chunk.glb", bytes);
  expectLoadError(dir_ / "long_json_chunk.glb", {kTruncated});
}

TEST_F(BadInput, GlbHeaderLengthBeyondFile) {
  std::vector<uint8_t> bytes = controlGlbBytes();
  put32(bytes, 8, static_cast<uint32_t>(bytes.size() + 1000));
  writeBytes(dir_ / "long_header.glb", bytes);
  expectLoadError(dir_ / "long_header.glb", {kTruncated});
}

TEST_F(BadInput, GlbTruncatedHeader) {
  GltfBuilder b = makeQuadScene();
  b.writeGlb(dir_ / "short_header.glb");
  std::vector<uint8_t> bytes = readBytes(dir_ / "short_header.glb");
  bytes.resize(7);
  writeBytes(dir_ / "short_header.glb", bytes);
  expectLoadError(dir_ / "short_header.glb", {kTruncated + "|header|glb"});
}

// ---------------------------------------------------------------------------------------------
// JSON and asset.

TEST_F(BadInput, BadJsonSyntax) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  std::string text = b.finalDocument(dir_ / "syntax.gltf", true, false).dump(2);
  text.insert(text.find('{') + 1, "\"asset\" {,");  // missing ':' and a stray ','
  writeText(dir_ / "syntax.gltf", text);
  expectLoadError(dir_ / "syntax.gltf", {"json|parse|syntax"});
}

// A number past double's range: nlohmann throws out_of_range, not parse_error; it was reported
// as an internal error without the file.
TEST_F(BadInput, JsonNumberOverflow) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  std::string text = b.finalDocument(dir_ / "overflow.gltf", true, false).dump(2);
  text.insert(text.find('{') + 1, "\"extras\": {\"big\": 1e999},");
  writeText(dir_ / "overflow.gltf", text);
  expectLoadError(dir_ / "overflow.gltf", {"json", "overflow"});
}

TEST_F(BadInput, AssetVersion1) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["asset"]["version"] = "1.0";
  expectLoadError(write(b, dir_ / "version1.gltf"), {"version"});
}

TEST_F(BadInput, MissingAsset) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json().erase("asset");
  expectLoadError(write(b, dir_ / "no_asset.gltf"), {"asset"});
}

// ---------------------------------------------------------------------------------------------
// Dangling indices.

TEST_F(BadInput, DanglingSceneIndex) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["scene"] = 3;
  expectLoadError(write(b, dir_ / "dangling_scene.gltf"), {"scene", kDangling});
}

TEST_F(BadInput, DanglingSceneRootNode) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.setSceneRoots({0, 9});
  expectLoadError(write(b, dir_ / "dangling_root.gltf"), {"node", kDangling});
}

TEST_F(BadInput, DanglingNodeChild) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["nodes"][0]["children"] = {9};
  expectLoadError(write(b, dir_ / "dangling_child.gltf"), {"node|child", kDangling});
}

TEST_F(BadInput, DanglingNodeMesh) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["nodes"][0]["mesh"] = 4;
  expectLoadError(write(b, dir_ / "dangling_mesh.gltf"), {"mesh", kDangling});
}

// A zero quaternion has no rotation to give; normalized it was NaN, and a light under it lit
// nothing, silently.
TEST_F(BadInput, ZeroRotationQuaternion) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["nodes"][0]["rotation"] = {0.0, 0.0, 0.0, 0.0};
  expectLoadError(write(b, dir_ / "zero_rotation.gltf"), {"rotation", "quaternion"});
}

TEST_F(BadInput, NegativeMaterialIndex) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["meshes"][0]["primitives"][0]["material"] = -2;
  expectLoadError(write(b, dir_ / "negative_material.gltf"), {"material"});
}

TEST_F(BadInput, DanglingAttributeAccessor) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 99;
  expectLoadError(write(b, dir_ / "dangling_position.gltf"), {"accessor|position", kDangling});
}

TEST_F(BadInput, DanglingIndexAccessor) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["meshes"][0]["primitives"][0]["indices"] = 99;
  expectLoadError(write(b, dir_ / "dangling_indices.gltf"), {"accessor|indices", kDangling});
}

TEST_F(BadInput, DanglingAccessorBufferView) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).position]["bufferView"] = 50;
  expectLoadError(write(b, dir_ / "dangling_view.gltf"), {"bufferView|buffer view", kDangling});
}

TEST_F(BadInput, DanglingBufferViewBuffer) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["bufferViews"][b.refs(0).positionView]["buffer"] = 3;
  expectLoadError(write(b, dir_ / "dangling_buffer.gltf"), {"buffer", kDangling});
}

TEST_F(BadInput, DanglingMaterial) {
  GltfBuilder b = makeQuadScene();
  b.addMaterial({{"name", "only"}});
  b.json()["meshes"][0]["primitives"][0]["material"] = 0;
  expectControlLoads(b, dir_);
  b.json()["meshes"][0]["primitives"][0]["material"] = 4;
  expectLoadError(write(b, dir_ / "dangling_material.gltf"), {"material", kDangling});
}

TEST_F(BadInput, DanglingTextureIndex) {
  writeBytes(dir_ / "white.png", kPng1x1);
  GltfBuilder b = makeTexturedQuadScene("white.png");
  expectControlLoads(b, dir_);
  b.json()["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 7;
  expectLoadError(write(b, dir_ / "dangling_texture.gltf"), {"texture", kDangling});
}

TEST_F(BadInput, DanglingTextureSource) {
  writeBytes(dir_ / "white.png", kPng1x1);
  GltfBuilder b = makeTexturedQuadScene("white.png");
  expectControlLoads(b, dir_);
  b.json()["textures"][0]["source"] = 5;
  expectLoadError(write(b, dir_ / "dangling_source.gltf"), {"image|source", kDangling});
}

// ---------------------------------------------------------------------------------------------
// Ranges and sizes.

TEST_F(BadInput, AccessorBeyondBufferView) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).position]["byteOffset"] = 4;  // 4 + 48 > 48
  expectLoadError(write(b, dir_ / "accessor_range.gltf"), {"accessor", kTooLong});
}

TEST_F(BadInput, BufferViewBeyondBuffer) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  // The index view is the last one and ends where the buffer ends.
  json& view = b.json()["bufferViews"][b.refs(0).indicesView];
  ASSERT_EQ(view["byteOffset"].get<size_t>() + view["byteLength"].get<size_t>(), b.bin.size());
  view["byteLength"] = view["byteLength"].get<size_t>() + 64;
  expectLoadError(write(b, dir_ / "view_range.gltf"), {"buffer", kTooLong});
}

TEST_F(BadInput, IndexValueOutOfRange) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  const size_t offset = b.json()["bufferViews"][b.refs(0).indicesView]["byteOffset"].get<size_t>();
  const uint16_t bad = 200;  // the quad has 4 vertices
  std::memcpy(b.bin.data() + offset + 2 * 2, &bad, 2);
  expectLoadError(write(b, dir_ / "index_value.gltf"),
                  {"index|indices|vertex|vertices", "range|bound|exceed|invalid|count|large|than"});
}

TEST_F(BadInput, IndexValueOutOfRangeUint32) {
  MeshData quad = makeQuad();
  quad.indexComponentType = kUnsignedInt;
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({quad})}});
  expectControlLoads(b, dir_);
  const size_t offset = b.json()["bufferViews"][b.refs(0).indicesView]["byteOffset"].get<size_t>();
  const uint32_t bad = 0xFFFFFFFFu;
  std::memcpy(b.bin.data() + offset + 4 * 4, &bad, 4);
  expectLoadError(write(b, dir_ / "index_value32.gltf"),
                  {"index|indices|vertex|vertices", "range|bound|exceed|invalid|count|large|than"});
}

TEST_F(BadInput, HugeAccessorCount) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).position]["count"] = 4000000000u;
  expectLoadError(write(b, dir_ / "huge_count.gltf"), {"accessor", kTooLong + "|count|large"});
}

TEST_F(BadInput, HugeIndexAccessorCount) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).indices]["count"] = 4000000002u;
  expectLoadError(write(b, dir_ / "huge_index_count.gltf"),
                  {"accessor|indices", kTooLong + "|count|large"});
}

// ---------------------------------------------------------------------------------------------
// Types and strides.

TEST_F(BadInput, BadComponentType) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).position]["componentType"] = 5130;
  expectLoadError(write(b, dir_ / "component_5130.gltf"),
                  {"componentType|component type|component"});
}

TEST_F(BadInput, PositionUnsignedInt) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).position]["componentType"] = kUnsignedInt;
  expectLoadError(write(b, dir_ / "position_uint.gltf"),
                  {"componentType|component type|component|position|float"});
}

TEST_F(BadInput, BadAccessorType) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.json()["accessors"][b.refs(0).position]["type"] = "VEC7";
  expectLoadError(write(b, dir_ / "type_vec7.gltf"), {"type|vec"});
}

// Points meshes[0]'s POSITION at a new interleaved-style view with `stride` bytes per vertex.
void usePositionStride(GltfBuilder& b, int stride) {
  const std::vector<glm::vec3> positions = {
      {-0.5f, 0, 0.5f}, {0.5f, 0, 0.5f}, {0.5f, 0, -0.5f}, {-0.5f, 0, -0.5f}};
  while (b.bin.size() % 4 != 0) b.bin.push_back(0);
  const size_t offset = b.bin.size();
  const size_t length = (positions.size() - 1) * stride + sizeof(glm::vec3);
  b.bin.resize(offset + length + 4, 0);
  for (size_t i = 0; i < positions.size(); ++i) {
    std::memcpy(b.bin.data() + offset + i * stride, &positions[i], sizeof(glm::vec3));
  }
  json& views = b.json()["bufferViews"];
  views.push_back({{"buffer", 0},
                   {"byteOffset", offset},
                   {"byteLength", length},
                   {"byteStride", stride},
                   {"target", 34962}});
  b.json()["accessors"][b.refs(0).position]["bufferView"] = views.size() - 1;
}

TEST_F(BadInput, ByteStrideSmallerThanElement) {
  GltfBuilder b = makeQuadScene();
  usePositionStride(b, 12);
  expectControlLoads(b, dir_);
  b.json()["bufferViews"][b.json()["accessors"][b.refs(0).position]["bufferView"].get<int>()]
          ["byteStride"] = 4;
  expectLoadError(write(b, dir_ / "stride_4.gltf"), {"stride"});
}

TEST_F(BadInput, ByteStrideNotMultipleOf4) {
  {
    GltfBuilder control = makeQuadScene();
    usePositionStride(control, 16);
    expectControlLoads(control, dir_);
  }
  GltfBuilder b = makeQuadScene();
  usePositionStride(b, 14);
  expectLoadError(write(b, dir_ / "stride_14.gltf"), {"stride"});
}

// ---------------------------------------------------------------------------------------------
// Node hierarchy.

TEST_F(BadInput, NodeCycle) {
  GltfBuilder b = makeQuadScene();
  b.addNode({{"name", "child"}});
  b.json()["nodes"][0]["children"] = {1};
  b.setSceneRoots({0});
  expectControlLoads(b, dir_);
  b.json()["nodes"][1]["children"] = {0};
  expectLoadError(write(b, dir_ / "cycle.gltf"), {"cycle|cyclic|loop|recurs|parent|hierarch"});
}

TEST_F(BadInput, NodeIsItsOwnChild) {
  GltfBuilder b = makeQuadScene();
  b.setSceneRoots({0});
  expectControlLoads(b, dir_);
  b.json()["nodes"][0]["children"] = {0};
  expectLoadError(write(b, dir_ / "own_child.gltf"),
                  {"cycle|cyclic|loop|recurs|parent|hierarch|itself"});
}

TEST_F(BadInput, NodeWithTwoParents) {
  GltfBuilder b = makeQuadScene();
  b.addNode({{"name", "a"}, {"children", {0}}});
  b.addNode({{"name", "b"}});
  b.setSceneRoots({1, 2});
  expectControlLoads(b, dir_);
  b.json()["nodes"][2]["children"] = {0};
  expectLoadError(write(b, dir_ / "two_parents.gltf"), {"parent|cycle|hierarch|child"});
}

// ---------------------------------------------------------------------------------------------
// Buffer data.

TEST_F(BadInput, ExternalBinTooShort) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_);
  b.writeGltf(dir_ / "short_bin.gltf");
  std::vector<uint8_t> data = readBytes(dir_ / "short_bin.bin");
  data.resize(data.size() / 2);
  writeBytes(dir_ / "short_bin.bin", data);
  expectLoadError(dir_ / "short_bin.gltf", {"buffer|bin", kTruncated + "|small|expect"});
}

TEST_F(BadInput, DataUriTooShort) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_, ".gltf", true);
  std::vector<uint8_t> half(b.bin.begin(), b.bin.begin() + b.bin.size() / 2);
  b.json()["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64Encode(half);
  expectLoadError(write(b, dir_ / "short_data_uri.gltf"),
                  {"buffer|uri|data", kTruncated + "|small|expect"});
}

TEST_F(BadInput, DataUriBadBase64) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_, ".gltf", true);
  b.json()["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@@!!!!****####";
  expectLoadError(write(b, dir_ / "bad_base64.gltf"), {"base64|uri|data"});
}

TEST_F(BadInput, DataUriWithoutComma) {
  GltfBuilder b = makeQuadScene();
  expectControlLoads(b, dir_, ".gltf", true);
  b.json()["buffers"][0]["uri"] = "data:foo";
  expectLoadError(write(b, dir_ / "data_no_comma.gltf"), {"uri|data"});
}

// ---------------------------------------------------------------------------------------------
// Non-finite positions.

TEST_F(BadInput, NanPosition) {
  MeshData quad = makeQuad();
  quad.positions[1].x = std::numeric_limits<float>::quiet_NaN();
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({quad})}});
  expectLoadError(write(b, dir_ / "nan_position.gltf"), {kNonFinite});
}

TEST_F(BadInput, InfPosition) {
  MeshData quad = makeQuad();
  quad.positions[2].y = std::numeric_limits<float>::infinity();
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({quad})}});
  expectLoadError(write(b, dir_ / "inf_position.glb"), {kNonFinite});
}

// ---------------------------------------------------------------------------------------------
// URIs that leave the model's folder. The target files exist and hold valid data, so only a
// refusal makes these fail.

TEST_F(BadInput, BufferUriOutsideModelFolder) {
  GltfBuilder b = quadSceneWithOutsideBin(dir_ / "model");
  writeBytes(dir_ / "model" / "inside.bin", b.bin);
  b.json()["buffers"][0]["uri"] = "inside.bin";
  expectControlLoads(b, dir_ / "model");
  b.json()["buffers"][0]["uri"] = "../outside.bin";
  expectLoadError(write(b, dir_ / "model" / "escape.gltf"), {kOutside});
}

TEST_F(BadInput, BufferUriOutsideModelFolderViaSubdir) {
  GltfBuilder b = quadSceneWithOutsideBin(dir_ / "model" / "sub");
  b.json()["buffers"][0]["uri"] = "sub/../../outside.bin";
  expectLoadError(write(b, dir_ / "model" / "escape_sub.gltf"), {kOutside});
}

TEST_F(BadInput, BufferUriAbsoluteEtcPasswd) {
  GltfBuilder b = makeQuadScene();
  b.json()["buffers"][0]["uri"] = "/etc/passwd";
  expectLoadError(write(b, dir_ / "etc_passwd.gltf"), {kOutside});
}

TEST_F(BadInput, BufferUriAbsoluteToValidFile) {
  GltfBuilder b = quadSceneWithOutsideBin(dir_ / "model");
  b.json()["buffers"][0]["uri"] = fs::absolute(dir_ / "outside.bin").string();
  expectLoadError(write(b, dir_ / "model" / "absolute.gltf"), {kOutside});
}

TEST_F(BadInput, BufferUriFileSchemeEtcPasswd) {
  GltfBuilder b = makeQuadScene();
  b.json()["buffers"][0]["uri"] = "file:///etc/passwd";
  expectLoadError(write(b, dir_ / "file_scheme.gltf"), {kOutside + "|scheme|file:|uri"});
}

TEST_F(BadInput, BufferUriFileSchemeToValidFile) {
  GltfBuilder b = quadSceneWithOutsideBin(dir_ / "model");
  b.json()["buffers"][0]["uri"] = "file://" + fs::absolute(dir_ / "outside.bin").string();
  expectLoadError(write(b, dir_ / "model" / "file_scheme_valid.gltf"),
                  {kOutside + "|scheme|file:|uri"});
}

// ---------------------------------------------------------------------------------------------
// Nothing to bake.

TEST_F(BadInput, OnlyPoints) {
  MeshData points = makeQuad();
  points.mode = kModePoints;
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({points})}});
  expectLoadError(write(b, dir_ / "points.gltf"), {kNoTriangles});
}

TEST_F(BadInput, NoMeshes) {
  GltfBuilder b;
  b.addNode({{"name", "empty"}, {"translation", {1.0, 0.0, 0.0}}});
  expectLoadError(write(b, dir_ / "no_meshes.gltf"), {kNoTriangles});
}

TEST_F(BadInput, AllTrianglesDegenerate) {
  MeshData line = makeQuad();
  line.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};  // collinear: zero area
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({line})}});
  expectLoadError(write(b, dir_ / "all_degenerate.gltf"), {kNoTriangles});
}

// ---------------------------------------------------------------------------------------------
// Deep nesting: may error or load, must not crash. Run in a child process so that a stack
// overflow fails this test instead of ending the whole suite.

// Loads `path`, then removes `dir` (the child's own copy of the test directory: it exits without
// running TearDown) and exits 0 unless loadScene threw something other than lightbake::Error.
void loadInChild(const fs::path& path, const fs::path& dir) {
  int code = 0;
  try {
    Scene s = loadScene(path);
    std::fprintf(stderr, "loaded: %zu triangles\n", s.triangleCount());
  } catch (const lightbake::Error& e) {
    std::fprintf(stderr, "lightbake::Error: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "non-lightbake exception: %s\n", e.what());
    code = 2;
  } catch (...) {
    code = 3;
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  std::_Exit(code);
}

void BadInput::expectChildLoadSurvives(const fs::path& path) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(loadInChild(path, dir_), ::testing::ExitedWithCode(0), "");
}

TEST_F(BadInput, DeeplyNestedArraysInExtras) {
  const fs::path path = dir_ / "deep_arrays.gltf";
  writeText(path, withDeepExtras(makeQuadScene(), path, "[", "", "]", 100000));
  expectChildLoadSurvives(path);
}

TEST_F(BadInput, DeeplyNestedObjectsInExtras) {
  const fs::path path = dir_ / "deep_objects.gltf";
  writeText(path, withDeepExtras(makeQuadScene(), path, "{\"a\":", "0", "}", 100000));
  expectChildLoadSurvives(path);
}

TEST_F(BadInput, DeeplyNestedArraysInGlb) {
  GltfBuilder b = makeQuadScene();
  const fs::path path = dir_ / "deep_arrays.glb";
  // Build the GLB around the deep JSON text by hand (the builder's writer dumps the document).
  b.writeGlb(path);
  std::vector<uint8_t> glb = readBytes(path);
  const size_t jsonLength = get32(glb, 12);
  std::vector<uint8_t> binChunk(glb.begin() + 20 + jsonLength, glb.end());
  std::string text = b.finalDocument(path, false, true).dump();
  std::string deep = ",\"extras\":" + std::string(100000, '[') + std::string(100000, ']');
  text.insert(text.rfind('}'), deep);
  while (text.size() % 4 != 0) text.push_back(' ');
  std::vector<uint8_t> out(12 + 8);
  out.reserve(20 + text.size() + binChunk.size());
  put32(out, 0, 0x46546C67u);
  put32(out, 4, 2);
  put32(out, 8, static_cast<uint32_t>(20 + text.size() + binChunk.size()));
  put32(out, 12, static_cast<uint32_t>(text.size()));
  put32(out, 16, 0x4E4F534Au);
  out.insert(out.end(), text.begin(), text.end());
  out.insert(out.end(), binChunk.begin(), binChunk.end());
  writeBytes(path, out);
  expectChildLoadSurvives(path);
}

// ---------------------------------------------------------------------------------------------
// OBJ.

TEST_F(BadInput, ObjFaceIndexOutOfRange) {
  writeText(dir_ / "control.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectLoads(dir_ / "control.obj");
  writeText(dir_ / "face_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  expectLoadError(dir_ / "face_range.obj", {"face|index|vertex|vertices", kDangling});
}

TEST_F(BadInput, ObjNegativeFaceIndexOutOfRange) {
  writeText(dir_ / "control.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n");
  expectLoads(dir_ / "control.obj");
  writeText(dir_ / "negative_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -9\n");
  expectLoadError(dir_ / "negative_range.obj", {"face|index|vertex|vertices", kDangling});
}

// Past int's range: the reader's conversion wraps it; it was reported as "vertex -2147483644".
TEST_F(BadInput, ObjFaceIndexPastIntRange) {
  writeText(dir_ / "huge_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2147483648\n");
  expectLoadError(dir_ / "huge_index.obj", {"index out of range", "3 vertices"});
}

TEST_F(BadInput, ObjNoFaces) {
  writeText(dir_ / "no_faces.obj", "# only vertices\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  expectLoadError(dir_ / "no_faces.obj", {"face|" + kNoTriangles});
}

TEST_F(BadInput, ObjNanVertex) {
  writeText(dir_ / "control.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectLoads(dir_ / "control.obj");
  writeText(dir_ / "nan_vertex.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectLoadError(dir_ / "nan_vertex.obj", {kNonFinite + "|number"});
}

// ---------------------------------------------------------------------------------------------
// Recoverable problems: load with a warning.

TEST_F(BadInput, MissingTextureImageWarns) {
  GltfBuilder b = makeTexturedQuadScene("missing.png");
  Scene s = expectLoads(write(b, dir_ / "missing_texture.gltf"));
  EXPECT_EQ(s.triangleCount(), 2u);
  ASSERT_FALSE(s.warnings.empty()) << "a missing texture image must be reported in warnings";
  bool named = false;
  for (const std::string& w : s.warnings) {
    std::cout << "[  warning ] " << w << "\n";
    named = named || matches(w, "missing.png");
  }
  EXPECT_TRUE(named) << "no warning names missing.png";
}

// In a child process that SIGALRM ends after 10 s (a decoder looping forever fails the test
// instead of hanging it), runs `check`, which prints what it saw and returns whether it holds;
// the child removes `dir` (it never runs TearDown) and exits 0 when it holds.
template <typename Check>
void expectPromptly(const fs::path& dir, Check check) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        alarm(10);
        int code = 3;
        try {
          code = check() ? 0 : 1;
        } catch (const std::exception& e) {
          std::fprintf(stderr, "unexpected exception: %s\n", e.what());
        }
        std::error_code ec;
        fs::remove_all(dir, ec);
        std::_Exit(code);
      },
      ::testing::ExitedWithCode(0), "");
}

// loadScene(path) loads, and a warning names `image` and has every needle.
bool warnsAboutImage(const fs::path& path, const std::string& image,
                     std::initializer_list<std::string> needles) {
  const Scene s = loadScene(path);
  bool found = false;
  for (const std::string& w : s.warnings) {
    std::fprintf(stderr, "warning: %s\n", w.c_str());
    bool all = matches(w, image);
    for (const std::string& needle : needles) all = all && matches(w, needle);
    found = found || all;
  }
  if (!found) std::fprintf(stderr, "no warning names %s with the expected words\n", image.c_str());
  return found;
}

// A Radiance header for W x H (FORMAT line unless `format` is empty) and the bytes after it.
std::vector<uint8_t> radiance(int width, int height, const std::vector<uint8_t>& data,
                              const std::string& format = "FORMAT=32-bit_rle_rgbe\n") {
  const std::string header = "#?RADIANCE\n# made by a test\n" + format + "\n-Y " +
                             std::to_string(height) + " +X " + std::to_string(width) + "\n";
  std::vector<uint8_t> bytes(header.begin(), header.end());
  bytes.insert(bytes.end(), data.begin(), data.end());
  return bytes;
}

// One run-length record of `width` pixels, each channel one run (count 128 + n, then the
// byte), except that the red channel is written as literals (count n, then n bytes) holding
// 128 + x, so both kinds of record are read. Pixel x = ((128 + x) / 256 * 2, 0.5, 0.5, ...).
std::vector<uint8_t> rleRow(int width) {
  std::vector<uint8_t> row = {2, 2, static_cast<uint8_t>(width >> 8),
                              static_cast<uint8_t>(width & 0xff)};
  for (int x = 0; x < width;) {  // red: literals of up to 128
    const int n = std::min(128, width - x);
    row.push_back(static_cast<uint8_t>(n));
    for (int k = 0; k < n; ++k) row.push_back(static_cast<uint8_t>(128 + ((x + k) & 127)));
    x += n;
  }
  for (int channel = 1; channel < 4; ++channel)
    for (int x = 0; x < width;) {  // green, blue, exponent: runs of up to 127
      const int n = std::min(127, width - x);
      row.push_back(static_cast<uint8_t>(128 + n));
      row.push_back(channel == 3 ? 129 : 128);  // exponent 129: mantissa / 256 * 2
      x += n;
    }
  return row;
}

std::vector<uint8_t> rleImage(int width, int height) {
  std::vector<uint8_t> data;
  for (int y = 0; y < height; ++y) {
    const std::vector<uint8_t> row = rleRow(width);
    data.insert(data.end(), row.begin(), row.end());
  }
  return data;
}

// In a child (so that a hang fails the test), loadEnvironmentMap(path) throws lightbake::Error
// naming the file with every needle. With `capAddressSpace` the child may map at most 768 MiB
// more than it holds when it starts, so that allocating for a huge declared image fails it.
void expectSkyError(const fs::path& dir, const fs::path& path,
                    std::initializer_list<std::string> needles, bool capAddressSpace = false) {
  expectPromptly(dir, [&] {
    if (capAddressSpace) {
      long pages = 0;
      if (std::FILE* statm = std::fopen("/proc/self/statm", "r")) {
        if (std::fscanf(statm, "%ld", &pages) != 1) pages = 0;
        std::fclose(statm);
      }
      const rlim_t cap = static_cast<rlim_t>(pages) * static_cast<rlim_t>(sysconf(_SC_PAGESIZE)) +
                         (rlim_t(768) << 20);
      const rlimit limit{cap, cap};
      if (pages == 0 || setrlimit(RLIMIT_AS, &limit) != 0) return false;
    }
    try {
      const EnvironmentMap map = loadEnvironmentMap(path);
      std::fprintf(stderr, "loaded %d x %d\n", map.width, map.height);
      return false;
    } catch (const lightbake::Error& e) {
      std::fprintf(stderr, "lightbake::Error: %s\n", e.what());
      bool ok = matches(e.what(), path.filename().string());
      for (const std::string& needle : needles) ok = ok && matches(e.what(), needle);
      return ok;
    }
  });
}

// The controls: run-length and flat files, with and without a FORMAT line, read exactly.
TEST_F(BadInput, SkyRadianceControlsLoad) {
  writeBytes(dir_ / "rle.hdr", radiance(200, 3, rleImage(200, 3)));
  const EnvironmentMap rle = loadEnvironmentMap(dir_ / "rle.hdr");
  ASSERT_EQ(rle.width, 200);
  ASSERT_EQ(rle.height, 3);
  for (int x : {0, 1, 127, 128, 199})
    EXPECT_EQ(rle.radiance[2 * 200 + x], glm::vec3((128 + (x & 127)) / 128.0f, 1.0f, 1.0f))
        << "x = " << x;
  writeBytes(dir_ / "no_format.hdr", radiance(200, 3, rleImage(200, 3), ""));
  EXPECT_EQ(loadEnvironmentMap(dir_ / "no_format.hdr").radiance, rle.radiance);
  // Flat: 4 x 2 (too narrow for run-length records), and 64 x 2 (wide enough, but not records).
  for (int width : {4, 64}) {
    std::vector<uint8_t> flat;
    for (int i = 0; i < width * 2; ++i) flat.insert(flat.end(), {128, 64, 32, 130});
    const fs::path path = dir_ / ("flat" + std::to_string(width) + ".hdr");
    writeBytes(path, radiance(width, 2, flat));
    const EnvironmentMap map = loadEnvironmentMap(path);
    ASSERT_EQ(map.width, width);
    ASSERT_EQ(map.height, 2);
    EXPECT_EQ(map.radiance.back(), glm::vec3(2.0f, 1.0f, 0.5f));
  }
}

// 64 wide, then the first bytes of a row: stb_image read zeros past the end and looped forever.
TEST_F(BadInput, SkyTruncatedRunLengthRowFailsPromptly) {
  std::vector<uint8_t> data = rleImage(64, 32);
  data.resize(4 + 1 + 10);  // the record header, a literal of 64 and 10 of its bytes
  writeBytes(dir_ / "rle_trunc.hdr", radiance(64, 32, data));
  expectSkyError(dir_, dir_ / "rle_trunc.hdr", {"truncated/corrupt Radiance HDR", "row 0"});
  // Cut anywhere in the last row, the file is still refused.
  const std::vector<uint8_t> whole = rleImage(64, 4);
  for (std::size_t cut : {whole.size() - 1, whole.size() - 3, whole.size() - 60}) {
    writeBytes(dir_ / "cut.hdr",
               radiance(64, 4, std::vector<uint8_t>(whole.begin(), whole.begin() + cut)));
    expectSkyError(dir_, dir_ / "cut.hdr", {"truncated/corrupt", "row 3"});
  }
}

// A literal of length 0 never advances: stb_image looped on it even in a whole file.
TEST_F(BadInput, SkyZeroLengthRecordIsCorrupt) {
  std::vector<uint8_t> data = rleImage(64, 2);
  data[4] = 0;
  writeBytes(dir_ / "zero_record.hdr", radiance(64, 2, data));
  expectSkyError(dir_, dir_ / "zero_record.hdr", {"truncated/corrupt", "row 0"});
  // A run longer than what is left of the row.
  data = rleImage(64, 2);
  data[4] = 128 + 100;
  writeBytes(dir_ / "long_run.hdr", radiance(64, 2, data));
  expectSkyError(dir_, dir_ / "long_run.hdr", {"truncated/corrupt", "remain"});
  // A record of another width.
  data = rleImage(64, 2);
  data[3] = 63;
  writeBytes(dir_ / "row_width.hdr", radiance(64, 2, data));
  expectSkyError(dir_, dir_ / "row_width.hdr", {"truncated/corrupt", "63"});
}

// 16000 x 8000 declared in a 100-byte file: refused from the data present, before anything
// W x H is allocated (stb would take 1.5 GB first); the child's address space is capped at
// 1 GiB so that such an allocation would fail the test.
TEST_F(BadInput, SkyHugeDeclaredSizeFailsFast) {
  writeBytes(dir_ / "big_dims.hdr", radiance(16000, 8000, {2, 2, 0x3e, 0x80, 0x80, 7, 7}));
  expectSkyError(dir_, dir_ / "big_dims.hdr", {"truncated/corrupt", "row 0"}, true);
  writeBytes(dir_ / "huge_dims.hdr", radiance(100000, 100000, {}));
  expectSkyError(dir_, dir_ / "huge_dims.hdr", {"over 32768", "at most"});
  writeBytes(dir_ / "too_many.hdr", radiance(32768, 32768, {}));
  expectSkyError(dir_, dir_ / "too_many.hdr", {"134217728 pixels in all"});
}

TEST_F(BadInput, SkyZeroRowsIsAnError) {
  writeBytes(dir_ / "zero_dims.hdr", radiance(64, 0, {}));
  expectSkyError(dir_, dir_ / "zero_dims.hdr", {"64 x 0", "at least 1 x 1"});
}

// 64 x 32 flat pixels need 8192 bytes; 200 are there.
TEST_F(BadInput, SkyTruncatedFlatData) {
  writeBytes(dir_ / "trunc.hdr", radiance(64, 32, std::vector<uint8_t>(200, 0x80)));
  expectSkyError(dir_, dir_ / "trunc.hdr", {"truncated/corrupt", "8192 bytes", "200"});
  writeBytes(dir_ / "narrow_trunc.hdr", radiance(4, 2, std::vector<uint8_t>(31, 0x80)));
  expectSkyError(dir_, dir_ / "narrow_trunc.hdr", {"truncated/corrupt", "32 bytes"});
}

TEST_F(BadInput, SkyHeaderProblems) {
  writeBytes(dir_ / "sky_png.hdr", kPng1x1);
  expectSkyError(dir_, dir_ / "sky_png.hdr", {"not a Radiance HDR file"});
  writeText(dir_ / "empty.hdr", "");
  expectSkyError(dir_, dir_ / "empty.hdr", {"not a Radiance HDR file"});
  writeText(dir_ / "header_only.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n");
  expectSkyError(dir_, dir_ / "header_only.hdr", {"truncated/corrupt", "header"});
  writeBytes(dir_ / "xyze.hdr",
             radiance(4, 1, std::vector<uint8_t>(16, 0x80), "FORMAT=32-bit_rle_xyze\n"));
  expectSkyError(dir_, dir_ / "xyze.hdr", {"32-bit_rle_xyze", "not supported"});
  std::string flipped = "#?RGBE\nFORMAT=32-bit_rle_rgbe\n\n+Y 1 +X 4\n" + std::string(16, '\x80');
  writeText(dir_ / "flipped.hdr", flipped);
  expectSkyError(dir_, dir_ / "flipped.hdr", {"+Y 1 +X 4", "-Y H +X W"});
  writeText(dir_ / "negative.hdr", "#?RGBE\n\n-Y -2 +X 4\n" + std::string(32, '\x80'));
  expectSkyError(dir_, dir_ / "negative.hdr", {"-Y -2 +X 4", "not supported"});
}

// A Radiance file named .png as a glTF texture (stb_image would loop on it forever), an empty
// image file and a truncated embedded PNG: each loads with a warning that names the image and
// says what is wrong.
TEST_F(BadInput, TextureNotPngOrJpegWarnsPromptly) {
  std::vector<uint8_t> data = rleImage(64, 32);
  data.resize(15);
  writeBytes(dir_ / "hangtex.png", radiance(64, 32, data));
  write(makeTexturedQuadScene("hangtex.png"), dir_ / "tex_hang.gltf");
  expectPromptly(dir_, [&] {
    return warnsAboutImage(dir_ / "tex_hang.gltf", "hangtex.png", {"not a PNG or JPEG"});
  });
  // Also from a .glb's bufferView.
  GltfBuilder b = makeTexturedQuadScene("unused");
  const std::vector<uint8_t> hdr = radiance(64, 32, data);
  b.json()["images"][0] = {{"name", "hdr in a view"},
                           {"mimeType", "image/png"},
                           {"bufferView", b.json()["bufferViews"].size()}};
  b.json()["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", b.bin.size()}, {"byteLength", hdr.size()}});
  b.bin.insert(b.bin.end(), hdr.begin(), hdr.end());
  write(b, dir_ / "tex_hang.glb");
  expectPromptly(dir_, [&] {
    return warnsAboutImage(dir_ / "tex_hang.glb", "hdr in a view", {"not a PNG or JPEG"});
  });
}

TEST_F(BadInput, EmptyTextureFileIsNotMissing) {
  writeText(dir_ / "empty.png", "");
  const fs::path path = write(makeTexturedQuadScene("empty.png"), dir_ / "tex_empty.gltf");
  const Scene s = expectLoads(path);
  bool named = false;
  for (const std::string& w : s.warnings) {
    std::cout << "[  warning ] " << w << "\n";
    if (!matches(w, "empty.png")) continue;
    named = true;
    EXPECT_TRUE(matches(w, "empty file")) << w;
    EXPECT_FALSE(matches(w, "missing")) << w;
  }
  EXPECT_TRUE(named) << "no warning names empty.png";
  EXPECT_EQ(s.materials.at(0).baseColorTexture.image, -1);
}

TEST_F(BadInput, TruncatedEmbeddedPngGivesAReason) {
  const std::vector<uint8_t> png = solidPng(8, 8, {10, 20, 30, 255});
  const std::vector<uint8_t> cut(png.begin(),
                                 png.begin() + static_cast<std::ptrdiff_t>(png.size() / 2));
  const fs::path path = write(makeTexturedQuadScene("data:image/png;base64," + base64Encode(cut)),
                              dir_ / "tex_cut.gltf");
  const Scene s = expectLoads(path);
  bool named = false;
  for (const std::string& w : s.warnings) {
    std::cout << "[  warning ] " << w << "\n";
    const std::size_t at = w.find("cannot be decoded: ");
    if (at == std::string::npos) continue;
    named = true;
    const std::string reason = w.substr(at + 19, w.find(';', at) - at - 19);
    EXPECT_FALSE(reason.empty()) << w;
  }
  EXPECT_TRUE(named) << "no warning says the image cannot be decoded";
  EXPECT_EQ(s.materials.at(0).baseColorTexture.image, -1);
}

TEST_F(BadInput, OneDegenerateTriangleAmongGood) {
  MeshData mesh = makeQuad();
  mesh.positions.push_back({0, 0, 0});
  mesh.positions.push_back({1, 0, 0});
  mesh.positions.push_back({2, 0, 0});  // collinear with the two above
  mesh.normals.assign(mesh.positions.size(), glm::vec3(0, 1, 0));
  mesh.uv0.resize(mesh.positions.size(), glm::vec2(0.0f));
  mesh.indices.insert(mesh.indices.end(), {4, 5, 6});
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({mesh})}});
  Scene s = expectLoads(write(b, dir_ / "one_degenerate.gltf"));
  EXPECT_EQ(s.stats.sourceTriangles, 3u);
  EXPECT_EQ(s.stats.degenerateTriangles, 1u);
  ASSERT_EQ(s.triangleDegenerate.size(), s.triangleCount());
  size_t flagged = 0;
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    const glm::uvec3 tri = s.triangles[t];
    const glm::vec3 e1 = s.positions[tri.y] - s.positions[tri.x];
    const glm::vec3 e2 = s.positions[tri.z] - s.positions[tri.x];
    const bool zeroArea = glm::length(glm::cross(e1, e2)) == 0.0f;
    EXPECT_EQ(s.triangleDegenerate[t] != 0, zeroArea) << "triangle " << t;
    flagged += s.triangleDegenerate[t] != 0;
  }
  EXPECT_EQ(flagged, 1u);
}

}  // namespace
}  // namespace lightbake::test

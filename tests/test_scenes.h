// Test helpers: write glTF 2.0 files (.gltf + .bin, .gltf with a data URI, .glb) from code, and
// small file-system utilities. Tests build a valid document, break one thing through json() or
// buffer(), and write it. Also the scenes, light-map UVs, PNG images and UV measurements that
// more than one test file (or export_samples) uses. Nothing here depends on GoogleTest, so that
// export_samples can use it too.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <lightbake/io.h>
#include <lightbake/pack.h>
#include <lightbake/scene.h>
#include <lightbake/unwrap.h>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace lightbake::test {

// The repository's root (set by tests/CMakeLists.txt: __FILE__ may be relative under a compiler
// cache), and the shared real scenes beside it, which may be absent.
inline std::filesystem::path sourceDir() {
  return LIGHTBAKE_SOURCE_DIR;
}
inline std::filesystem::path sharedScenes() {
  return (sourceDir() / ".." / "shared" / "scenes").lexically_normal();
}

// glTF constants used by the builder and the tests.
// A 1x1 RGBA PNG, for tests that need a real image file.
inline const std::vector<std::uint8_t> kPng1x1 = {
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
    0x44, 0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x06, 0x00, 0x00,
    0x00, 0x1f, 0x15, 0xc4, 0x89, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x44, 0x41, 0x54, 0x78,
    0x9c, 0x63, 0xf8, 0xdf, 0xe0, 0xf0, 0x1f, 0x00, 0x07, 0x00, 0x02, 0xbf, 0x2b, 0xd7,
    0xc7, 0xe2, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};

inline constexpr int kByte = 5120;
inline constexpr int kUnsignedByte = 5121;
inline constexpr int kShort = 5122;
inline constexpr int kUnsignedShort = 5123;
inline constexpr int kUnsignedInt = 5125;
inline constexpr int kFloat = 5126;
inline constexpr int kModePoints = 0;
inline constexpr int kModeLines = 1;
inline constexpr int kModeTriangles = 4;
inline constexpr int kModeTriangleStrip = 5;
inline constexpr int kModeTriangleFan = 6;

// One primitive of a mesh.
struct MeshData {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;  // optional: empty writes no NORMAL
  std::vector<glm::vec2> uv0;      // optional: empty writes no TEXCOORD_0
  std::vector<uint32_t> indices;   // optional: empty = non-indexed
  int mode = kModeTriangles;
  int material = -1;           // -1: no "material" property
  int indexComponentType = 0;  // 0: by the largest index (5123 up to 65535, else 5125)
};

// What addMesh wrote for one primitive: accessor and bufferView indices (-1 where absent).
struct PrimitiveRefs {
  int position = -1, normal = -1, uv0 = -1, indices = -1;
  int positionView = -1, normalView = -1, uv0View = -1, indicesView = -1;
};

class GltfBuilder {
 public:
  GltfBuilder();

  // Appends a mesh with one primitive per entry and returns its index. Every attribute and the
  // indices get their own 4-aligned bufferView in buffer 0; POSITION gets min/max (non-finite
  // values are left out of min/max so that tests can write NaN positions).
  int addMesh(const std::vector<MeshData>& primitives, std::string name = "");
  // Free-form node / material / image / texture JSON; each returns the new index.
  int addNode(nlohmann::json node);
  int addMaterial(nlohmann::json material);
  int addImage(nlohmann::json image);
  int addTexture(nlohmann::json texture);
  // scenes[0].nodes. When never called, the writers use every node that no node lists as a child.
  void setSceneRoots(std::vector<int> roots);

  // The accessors/bufferViews addMesh wrote for meshes[mesh].primitives[primitive].
  const PrimitiveRefs& refs(int mesh, int primitive = 0) const;

  // The document, for arbitrary edits. buffers[0] ("byteLength", "uri") is filled in by the
  // writers: "byteLength" is set to buffer().size() unless a test changed it, and "uri" only
  // when absent (a test that sets "uri" itself gets no .bin / BIN chunk written).
  nlohmann::json& json() { return doc; }
  std::vector<uint8_t>& buffer() { return bin; }

  // The document exactly as the writers would write it (for `path`'s file name as .bin name).
  nlohmann::json finalDocument(const std::filesystem::path& path, bool embedBuffer, bool glb) const;

  // .gltf; the buffer goes to "<stem>.bin" beside it, or into a base64 data URI.
  void writeGltf(const std::filesystem::path& path, bool embedBufferAsDataUri = false) const;
  // .glb: 12-byte header, JSON chunk padded with spaces, BIN chunk padded with zeros.
  void writeGlb(const std::filesystem::path& path) const;
  // By `path`'s extension: .glb through writeGlb, anything else through writeGltf.
  void write(const std::filesystem::path& path, bool embedBufferAsDataUri = false) const;

  nlohmann::json doc;
  std::vector<uint8_t> bin;

 private:
  int append(const char* array, nlohmann::json value);
  int addView(const void* data, size_t bytes, int target);

  std::vector<std::vector<PrimitiveRefs>> refs_;
  bool rootsSet_ = false;
  int64_t syncedByteLength_ = 0;  // the buffers[0].byteLength addMesh last wrote
};

// The tests' pi: this header serves export_samples too, which does not see src/core/math.h.
inline constexpr double kPi = 3.14159265358979323846;

// Geometry helpers. A quad of side `size` in the XZ plane (y = 0) facing +Y, centred on the origin,
// with normals, UVs and 6 indices (2 triangles).
MeshData makeQuad(float size = 1.0f, int material = -1);
// An axis-aligned cube of half-size `half` around `centre`: 24 vertices, 12 outward-facing
// triangles, with normals and UVs.
MeshData makeCube(float half = 0.5f, glm::vec3 centre = glm::vec3(0.0f), int material = -1);
// A 3x3-vertex grid over [-1,1]^2 in XZ with a bump: smooth, distinct normals and TEXCOORD_0 at
// every vertex, 8 triangles facing +Y.
MeshData makeGrid(int material = -1);
// nx x nz cells of side `cell` in the XZ plane from the origin, facing +Y, with shared vertices.
MeshData gridPlane(int nx, int nz, float cell);
// A UV sphere of radius `r` (`segments` around, `rings` from pole to pole), smooth normals,
// outward-facing. Its quads are planar (symmetric trapezoids); `staggered` turns every other
// ring by half a segment, which makes every triangle a face of its own.
MeshData uvSphere(double r, int segments, int rings, bool staggered = false);
// An open cylinder of radius `r` and height `h` round the Y axis, smooth normals.
MeshData cylinder(double r, double h, int segments);
// A ramp winding `turns` round the Y axis between radii `inner` and `outer`, rising `rise` per
// turn, every face facing up.
MeshData helixRamp(double turns, int segmentsPerTurn, double inner, double outer, double rise);
// A builder holding one quad mesh placed by one root node: the smallest valid scene.
GltfBuilder makeQuadScene();
// Adds a KHR_lights_punctual light and a node carrying it (`node` holds its transform).
void addLight(GltfBuilder& b, nlohmann::json light, nlohmann::json node);

// Gives every primitive of every mesh in `b` the new material `material`; returns its index.
int setMaterialEverywhere(GltfBuilder& b, nlohmann::json material);

// ---------------------------------------------------------------------------------------------
// Scenes that export_test.cpp checks and export_samples writes for the glTF-Validator.

// One grid mesh ("grid") placed twice: node "left" at x = -3, node "right" at x = +3.
GltfBuilder instancedGridScene();
// A cube mesh and a grid mesh placed mirrored: the cube by a node of scale (-1, 1, 1); the grid
// by a child of scale (1, 1, -2) under a mirrored parent (the two mirrors cancel), and by a node
// of scale (1, -1, 1).
GltfBuilder mirroredScene();
// One mesh "mixed" of five primitives: a triangle strip (4 triangles), the same strip without
// indices (4), a fan (3), a non-indexed list (2) and an indexed grid without normals (8).
GltfBuilder stripsAndFansScene();
// A 2 m quad plus a collinear triangle on three new vertices and one with a repeated index:
// 4 triangles, 2 of them degenerate.
GltfBuilder degenerateScene();
// A grid whose material has a base-colour texture, `texturePng` written to the file
// `textureFile` (images[0], by its file name), and an emissive texture, `glowPng` in a data URI
// (images[1]).
GltfBuilder texturedScene(const std::filesystem::path& textureFile,
                          const std::vector<uint8_t>& texturePng,
                          const std::vector<uint8_t>& glowPng);
// Writes `objPath` (an OBJ with a quad and a pentagon) and "two.mtl" beside it, which it uses:
// materials "red" (Kd 0.8 0.1 0.1) and "blue" (Kd 0.1 0.2 0.9).
void writeTwoMaterialObj(const std::filesystem::path& objPath);

// A grid (makeGrid) whose attributes are stored every way a rebuild must gather: POSITION and
// NORMAL interleaved in a second buffer (a data URI), a sparse TEXCOORD_0, COLOR_0 as normalized
// bytes 4 apart, and a morph target. One mesh "rich" with weights {0.5}, one node at y = 1.
struct RichAttributesScene {
  GltfBuilder builder;
  MeshData grid;                                // positions, normals and indices as written
  std::vector<glm::vec2> uv0;                   // TEXCOORD_0 as it reads (the sparse values in)
  std::vector<std::array<uint8_t, 4>> colours;  // COLOR_0 per vertex (the 4th byte: padding)
  std::vector<glm::vec3> moves;                 // the morph target's POSITION per vertex
  int position = -1, colour = -1;               // the POSITION and COLOR_0 accessors
};
RichAttributesScene makeRichAttributesScene();

// ---------------------------------------------------------------------------------------------
// Light-map UVs for a loaded scene.

// A function of world position: every corner at one place gets one UV.
glm::vec2 smoothUV(const glm::vec3& p);
LightmapUVs smoothUVs(const Scene& s);
// Corner c of triangle `cell` of `cells` in its own cell of a grid over [lo, hi]^2.
glm::vec2 cellUV(std::size_t cell, std::size_t cells, int c, glm::vec2 lo = glm::vec2(0.0f),
                 glm::vec2 hi = glm::vec2(1.0f));
// Every triangle its own chart: no two corners share a UV.
LightmapUVs perTriangleUVs(const Scene& s);
// For instancedGridScene: instance "left" gets smooth UVs in the lower half, the other one a
// chart per triangle in the upper half.
LightmapUVs splitInstanceUVs(const Scene& s);

// ---------------------------------------------------------------------------------------------
// PNG images, written without an image library (stored deflate blocks), so that the expected
// pixels are known exactly.

// An 8-bit RGBA PNG of `width` x `height` pixels from `rgba` (4 bytes a pixel, rows top down).
std::vector<uint8_t> makePng(int width, int height, const std::vector<uint8_t>& rgba);
// The same with every pixel `rgba`.
std::vector<uint8_t> solidPng(int width, int height, std::array<uint8_t, 4> rgba);

// ---------------------------------------------------------------------------------------------
// Measuring UVs (unwrap_test.cpp, pack_test.cpp), independently of the library.

// Writes `b` as .gltf + .bin into a fresh directory (named after `name`), loads it and removes
// the directory.
Scene loadBuilt(const GltfBuilder& b, const std::string& name = "built");

const char* modeName(UnwrapMode m);
// Names the instances of a test parameterized by UnwrapMode ("Axis", "Charts").
struct ModeParamName {
  template <typename ParamInfo>
  std::string operator()(const ParamInfo& info) const {
    return modeName(info.param);
  }
};

// Corner k of triangle t, in world space.
glm::dvec3 corner(const Scene& s, uint32_t t, int k);
// The area of triangle t in world space, and of a UV triangle.
double area3(const Scene& s, uint32_t t);
double area2(const glm::dvec2 q[3]);

// Singular values of the linear map from the triangle's plane to UV: the eigenvalues of
// J J^T = B G^-1 B^T, with G the Gram matrix of the 3D edges and B the UV edges as columns.
struct Sigma {
  double max = 0.0, min = 0.0;
};
Sigma singularValues(const glm::dvec3 p[3], const glm::dvec2 q[3]);

// The page of triangle t, and its final UVs in texels of that page.
int pageOf(const Atlas& a, uint32_t t);
void atlasTexels(const Atlas& a, uint32_t t, glm::dvec2 q[3]);

// ---------------------------------------------------------------------------------------------
// Files.

// A fresh, empty directory under the system temp dir (removed first if it exists).
std::filesystem::path tempDir(const std::string& testName);
// For a fixture's TearDown: when `failed`, prints "[  kept    ] <dir>" and keeps the directory
// to be looked at; otherwise removes it.
void removeTempDirUnlessFailed(const std::filesystem::path& dir, bool failed);
void writeText(const std::filesystem::path& path, const std::string& text);
void writeBytes(const std::filesystem::path& path, const std::vector<uint8_t>& bytes);
std::vector<uint8_t> readBytes(const std::filesystem::path& path);
std::string base64Encode(const std::vector<uint8_t>& bytes);

}  // namespace lightbake::test

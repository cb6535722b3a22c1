// Test helpers: write glTF 2.0 files (.gltf + .bin, .gltf with a data URI, .glb) from code, and
// small file-system utilities. Tests build a valid document, break one thing through json() or
// buffer(), and write it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace lightbake::test {

// glTF constants used by the builder and the tests.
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

  nlohmann::json doc;
  std::vector<uint8_t> bin;

 private:
  int append(const char* array, nlohmann::json value);
  int addView(const void* data, size_t bytes, int target);

  std::vector<std::vector<PrimitiveRefs>> refs_;
  bool rootsSet_ = false;
  int64_t syncedByteLength_ = 0;  // the buffers[0].byteLength addMesh last wrote
};

// Geometry helpers. A quad of side `size` in the XZ plane (y = 0) facing +Y, centred on the origin,
// with normals, UVs and 6 indices (2 triangles).
MeshData makeQuad(float size = 1.0f, int material = -1);
// An axis-aligned cube of half-size `half` around `centre`: 24 vertices, 12 outward-facing
// triangles, with normals and UVs.
MeshData makeCube(float half = 0.5f, glm::vec3 centre = glm::vec3(0.0f), int material = -1);
// A builder holding one quad mesh placed by one root node: the smallest valid scene.
GltfBuilder makeQuadScene();

// A fresh, empty directory under the system temp dir (removed first if it exists).
std::filesystem::path tempDir(const std::string& testName);
void writeText(const std::filesystem::path& path, const std::string& text);
void writeBytes(const std::filesystem::path& path, const std::vector<uint8_t>& bytes);
std::vector<uint8_t> readBytes(const std::filesystem::path& path);
std::string base64Encode(const std::vector<uint8_t>& bytes);

}  // namespace lightbake::test

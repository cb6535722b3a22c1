#include "test_scenes.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <set>
#include <stdexcept>

#include <unistd.h>

namespace lightbake::test {

namespace fs = std::filesystem;
using Json = nlohmann::json;

GltfBuilder::GltfBuilder() {
  doc = Json::object();
  doc["asset"] = {{"version", "2.0"}, {"generator", "lightbake tests"}};
  doc["scene"] = 0;
  doc["scenes"] = Json::array({Json{{"nodes", Json::array()}}});
}

int GltfBuilder::append(const char* array, Json value) {
  if (!doc.contains(array) || !doc[array].is_array()) doc[array] = Json::array();
  doc[array].push_back(std::move(value));
  return static_cast<int>(doc[array].size()) - 1;
}

int GltfBuilder::addView(const void* data, size_t bytes, int target) {
  while (bin.size() % 4 != 0) bin.push_back(0);
  const size_t offset = bin.size();
  bin.resize(offset + bytes);
  if (bytes) std::memcpy(bin.data() + offset, data, bytes);
  Json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
  if (target) view["target"] = target;
  return append("bufferViews", std::move(view));
}

int GltfBuilder::addMesh(const std::vector<MeshData>& primitives, std::string name) {
  Json mesh = {{"primitives", Json::array()}};
  if (!name.empty()) mesh["name"] = name;
  std::vector<PrimitiveRefs> meshRefs;
  for (const MeshData& p : primitives) {
    PrimitiveRefs r;
    Json attributes = Json::object();

    // POSITION with min/max over the finite values.
    {
      r.positionView = addView(p.positions.data(), p.positions.size() * sizeof(glm::vec3), 34962);
      Json accessor = {{"bufferView", r.positionView},
                       {"componentType", kFloat},
                       {"count", p.positions.size()},
                       {"type", "VEC3"}};
      glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
      bool any = false;
      for (const glm::vec3& v : p.positions) {
        for (int k = 0; k < 3; ++k) {
          if (!std::isfinite(v[k])) continue;
          lo[k] = std::min(lo[k], v[k]);
          hi[k] = std::max(hi[k], v[k]);
          any = true;
        }
      }
      if (any) {
        for (int k = 0; k < 3; ++k) {
          if (lo[k] > hi[k]) lo[k] = hi[k] = 0.0f;  // a component with no finite value
        }
        accessor["min"] = {lo.x, lo.y, lo.z};
        accessor["max"] = {hi.x, hi.y, hi.z};
      }
      r.position = append("accessors", std::move(accessor));
      attributes["POSITION"] = r.position;
    }
    if (!p.normals.empty()) {
      r.normalView = addView(p.normals.data(), p.normals.size() * sizeof(glm::vec3), 34962);
      r.normal = append("accessors", {{"bufferView", r.normalView},
                                      {"componentType", kFloat},
                                      {"count", p.normals.size()},
                                      {"type", "VEC3"}});
      attributes["NORMAL"] = r.normal;
    }
    if (!p.uv0.empty()) {
      r.uv0View = addView(p.uv0.data(), p.uv0.size() * sizeof(glm::vec2), 34962);
      r.uv0 = append("accessors", {{"bufferView", r.uv0View},
                                   {"componentType", kFloat},
                                   {"count", p.uv0.size()},
                                   {"type", "VEC2"}});
      attributes["TEXCOORD_0"] = r.uv0;
    }

    Json primitive = {{"attributes", attributes}, {"mode", p.mode}};
    if (!p.indices.empty()) {
      uint32_t maxIndex = *std::max_element(p.indices.begin(), p.indices.end());
      int type = p.indexComponentType;
      if (type == 0) type = maxIndex <= 65535 ? kUnsignedShort : kUnsignedInt;
      std::vector<uint8_t> data;
      for (uint32_t i : p.indices) {
        if (type == kUnsignedByte) {
          data.push_back(static_cast<uint8_t>(i));
        } else if (type == kUnsignedShort) {
          uint16_t v = static_cast<uint16_t>(i);
          const auto* b = reinterpret_cast<const uint8_t*>(&v);
          data.insert(data.end(), b, b + 2);
        } else {  // 5125, or whatever a test asked for: written as 32-bit
          const auto* b = reinterpret_cast<const uint8_t*>(&i);
          data.insert(data.end(), b, b + 4);
        }
      }
      r.indicesView = addView(data.data(), data.size(), 34963);
      r.indices = append("accessors", {{"bufferView", r.indicesView},
                                       {"componentType", type},
                                       {"count", p.indices.size()},
                                       {"type", "SCALAR"}});
      primitive["indices"] = r.indices;
    }
    if (p.material >= 0) primitive["material"] = p.material;
    mesh["primitives"].push_back(std::move(primitive));
    meshRefs.push_back(r);
  }

  if (!doc.contains("buffers") || !doc["buffers"].is_array() || doc["buffers"].empty()) {
    doc["buffers"] = Json::array({Json::object()});
  }
  doc["buffers"][0]["byteLength"] = bin.size();
  syncedByteLength_ = static_cast<int64_t>(bin.size());

  refs_.push_back(std::move(meshRefs));
  return append("meshes", std::move(mesh));
}

int GltfBuilder::addNode(Json node) {
  return append("nodes", std::move(node));
}
int GltfBuilder::addMaterial(Json material) {
  return append("materials", std::move(material));
}
int GltfBuilder::addImage(Json image) {
  return append("images", std::move(image));
}
int GltfBuilder::addTexture(Json texture) {
  return append("textures", std::move(texture));
}

void GltfBuilder::setSceneRoots(std::vector<int> roots) {
  if (!doc.contains("scenes") || !doc["scenes"].is_array() || doc["scenes"].empty()) {
    doc["scenes"] = Json::array({Json::object()});
  }
  doc["scenes"][0]["nodes"] = roots;
  rootsSet_ = true;
}

const PrimitiveRefs& GltfBuilder::refs(int mesh, int primitive) const {
  return refs_.at(static_cast<size_t>(mesh)).at(static_cast<size_t>(primitive));
}

Json GltfBuilder::finalDocument(const fs::path& path, bool embedBuffer, bool glb) const {
  Json out = doc;
  if (!rootsSet_ && out.contains("scenes") && out["scenes"].is_array() && !out["scenes"].empty() &&
      out["scenes"][0].is_object()) {
    std::set<int64_t> children;
    size_t nodeCount = 0;
    if (out.contains("nodes") && out["nodes"].is_array()) {
      nodeCount = out["nodes"].size();
      for (const Json& n : out["nodes"]) {
        if (!n.is_object() || !n.contains("children") || !n["children"].is_array()) continue;
        for (const Json& c : n["children"]) {
          if (c.is_number_integer()) children.insert(c.get<int64_t>());
        }
      }
    }
    Json roots = Json::array();
    for (size_t i = 0; i < nodeCount; ++i) {
      if (!children.count(static_cast<int64_t>(i))) roots.push_back(i);
    }
    out["scenes"][0]["nodes"] = roots;
  }
  if (out.contains("buffers") && out["buffers"].is_array() && !out["buffers"].empty() &&
      out["buffers"][0].is_object()) {
    Json& b = out["buffers"][0];
    if (b.contains("byteLength") && b["byteLength"].is_number_integer() &&
        b["byteLength"].get<int64_t>() == syncedByteLength_) {
      b["byteLength"] = bin.size();
    }
    if (!b.contains("uri") && !glb) {
      if (embedBuffer) {
        b["uri"] = "data:application/octet-stream;base64," + base64Encode(bin);
      } else {
        b["uri"] = path.stem().string() + ".bin";
      }
    }
  }
  return out;
}

void GltfBuilder::writeGltf(const fs::path& path, bool embedBufferAsDataUri) const {
  Json out = finalDocument(path, embedBufferAsDataUri, false);
  const bool ownsBin = doc.contains("buffers") && doc["buffers"].is_array() &&
                       !doc["buffers"].empty() && doc["buffers"][0].is_object() &&
                       !doc["buffers"][0].contains("uri");
  writeText(path, out.dump(2));
  if (ownsBin && !embedBufferAsDataUri) {
    writeBytes(path.parent_path() / (path.stem().string() + ".bin"), bin);
  }
}

void GltfBuilder::writeGlb(const fs::path& path) const {
  Json out = finalDocument(path, false, true);
  const bool withBin = out.contains("buffers") && out["buffers"].is_array() &&
                       !out["buffers"].empty() && out["buffers"][0].is_object() &&
                       !out["buffers"][0].contains("uri");
  std::string text = out.dump();
  while (text.size() % 4 != 0) text.push_back(' ');
  std::vector<uint8_t> binChunk;
  if (withBin) {
    binChunk = bin;
    while (binChunk.size() % 4 != 0) binChunk.push_back(0);
  }

  std::vector<uint8_t> bytes;
  auto put32 = [&bytes](uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  const uint32_t total =
      static_cast<uint32_t>(12 + 8 + text.size() + (withBin ? 8 + binChunk.size() : 0));
  put32(0x46546C67u);  // "glTF"
  put32(2);
  put32(total);
  put32(static_cast<uint32_t>(text.size()));
  put32(0x4E4F534Au);  // "JSON"
  bytes.insert(bytes.end(), text.begin(), text.end());
  if (withBin) {
    put32(static_cast<uint32_t>(binChunk.size()));
    put32(0x004E4942u);  // "BIN\0"
    bytes.insert(bytes.end(), binChunk.begin(), binChunk.end());
  }
  writeBytes(path, bytes);
}

void GltfBuilder::write(const fs::path& path, bool embedBufferAsDataUri) const {
  if (path.extension() == ".glb") {
    writeGlb(path);
  } else {
    writeGltf(path, embedBufferAsDataUri);
  }
}

MeshData makeQuad(float size, int material) {
  const float h = 0.5f * size;
  MeshData m;
  m.positions = {{-h, 0, h}, {h, 0, h}, {h, 0, -h}, {-h, 0, -h}};
  m.normals.assign(4, glm::vec3(0, 1, 0));
  m.uv0 = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  m.indices = {0, 1, 2, 0, 2, 3};  // counter-clockwise seen from +Y
  m.material = material;
  return m;
}

MeshData uvSphere(double r, int segments, int rings, bool staggered) {
  MeshData m;
  m.positions.push_back({0, static_cast<float>(r), 0});
  m.normals.push_back({0, 1, 0});
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double turn = staggered && i % 2 == 1 ? 0.5 : 0.0;
      const double phi = kPi * i / rings, theta = 2 * kPi * (j + turn) / segments;
      const glm::dvec3 n(std::sin(phi) * std::cos(theta), std::cos(phi),
                         std::sin(phi) * std::sin(theta));
      m.positions.push_back(glm::vec3(r * n));
      m.normals.push_back(glm::vec3(n));
    }
  m.positions.push_back({0, static_cast<float>(-r), 0});
  m.normals.push_back({0, -1, 0});
  const auto south = static_cast<std::uint32_t>(m.positions.size() - 1);
  auto v = [&](int i, int j) {
    return static_cast<std::uint32_t>(1 + (i - 1) * segments + (j % segments));
  };
  for (int j = 0; j < segments; ++j)
    for (std::uint32_t k : {0u, v(1, j + 1), v(1, j)}) m.indices.push_back(k);
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j)
      for (std::uint32_t k :
           {v(i, j), v(i, j + 1), v(i + 1, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j)})
        m.indices.push_back(k);
  for (int j = 0; j < segments; ++j)
    for (std::uint32_t k : {v(rings - 1, j), v(rings - 1, j + 1), south}) m.indices.push_back(k);
  return m;
}

MeshData cylinder(double r, double h, int segments) {
  MeshData m;
  for (int j = 0; j < segments; ++j) {
    const double theta = 2 * kPi * j / segments;
    const glm::dvec3 n(std::cos(theta), 0, std::sin(theta));
    for (double y : {0.0, h}) {
      m.positions.push_back(glm::vec3(r * n + glm::dvec3(0, y, 0)));
      m.normals.push_back(glm::vec3(n));
    }
  }
  auto v = [&](int j, int top) { return static_cast<std::uint32_t>(2 * (j % segments) + top); };
  // Outward: (bottom j, top j, bottom j+1) has normal cross(up, tangent) = outward.
  for (int j = 0; j < segments; ++j)
    for (std::uint32_t k : {v(j, 0), v(j, 1), v(j + 1, 0), v(j + 1, 0), v(j, 1), v(j + 1, 1)})
      m.indices.push_back(k);
  return m;
}

MeshData makeCube(float half, glm::vec3 centre, int material) {
  MeshData m;
  m.material = material;
  // For each face: the outward normal n and two in-plane axes u, v with u x v = n.
  const glm::vec3 normals[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  for (const glm::vec3& n : normals) {
    glm::vec3 u = std::abs(n.y) > 0.5f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    u = glm::normalize(glm::cross(u, n));
    glm::vec3 v = glm::cross(n, u);
    const uint32_t base = static_cast<uint32_t>(m.positions.size());
    const glm::vec2 corners[4] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (const glm::vec2& c : corners) {
      m.positions.push_back(centre + half * (n + c.x * u + c.y * v));
      m.normals.push_back(n);
      m.uv0.push_back(0.5f * (c + glm::vec2(1.0f)));
    }
    for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
  }
  return m;
}

MeshData makeGrid(int material) {
  MeshData m;
  m.material = material;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const float x = float(i) - 1.0f, z = float(j) - 1.0f;
      m.positions.push_back({x, (i == 1 && j == 1) ? 0.5f : 0.0f, z});
      m.normals.push_back(glm::normalize(glm::vec3(-0.3f * x, 1.0f, -0.3f * z + 0.05f * i)));
      m.uv0.push_back({0.5f * float(i) + 0.01f * float(j), 0.5f * float(j)});
    }
  for (uint32_t j = 0; j < 2; ++j)
    for (uint32_t i = 0; i < 2; ++i) {
      const uint32_t a = 3 * j + i, b = a + 1, c = a + 3, d = a + 4;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});  // counter-clockwise from +Y
    }
  return m;
}

MeshData gridPlane(int nx, int nz, float cell) {
  MeshData m;
  for (int j = 0; j <= nz; ++j)
    for (int i = 0; i <= nx; ++i) {
      m.positions.push_back({i * cell, 0.0f, j * cell});
      m.normals.push_back({0, 1, 0});
    }
  auto v = [&](int i, int j) { return static_cast<uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < nz; ++j)
    for (int i = 0; i < nx; ++i)
      for (uint32_t k :
           {v(i, j + 1), v(i + 1, j + 1), v(i + 1, j), v(i, j + 1), v(i + 1, j), v(i, j)})
        m.indices.push_back(k);
  return m;
}

MeshData helixRamp(double turns, int segmentsPerTurn, double inner, double outer, double rise) {
  MeshData m;
  const int segments = static_cast<int>(std::lround(turns * segmentsPerTurn));
  for (int k = 0; k <= segments; ++k) {
    const double theta = 2.0 * kPi * turns * k / segments;
    const double y = rise * turns * k / segments;
    for (double r : {inner, outer}) {
      m.positions.push_back(glm::vec3(static_cast<float>(r * std::cos(theta)),
                                      static_cast<float>(y),
                                      static_cast<float>(r * std::sin(theta))));
      m.normals.push_back({0, 1, 0});
    }
  }
  for (uint32_t k = 0; k < static_cast<uint32_t>(segments); ++k) {
    const uint32_t i0 = 2 * k, o0 = 2 * k + 1, i1 = 2 * k + 2, o1 = 2 * k + 3;
    for (uint32_t v : {i0, i1, o0, i1, o1, o0}) m.indices.push_back(v);
  }
  return m;
}

void addLight(GltfBuilder& b, nlohmann::json light, nlohmann::json node) {
  nlohmann::json& lights = b.json()["extensions"]["KHR_lights_punctual"]["lights"];
  lights.push_back(std::move(light));
  node["extensions"]["KHR_lights_punctual"]["light"] = lights.size() - 1;
  b.addNode(std::move(node));
  b.json()["extensionsUsed"] = {"KHR_lights_punctual"};
}

GltfBuilder makeQuadScene() {
  GltfBuilder b;
  int mesh = b.addMesh({makeQuad()}, "quad");
  b.addNode({{"mesh", mesh}, {"name", "quad"}});
  return b;
}

int setMaterialEverywhere(GltfBuilder& b, Json material) {
  const int index = b.addMaterial(std::move(material));
  for (Json& mesh : b.json()["meshes"])
    for (Json& primitive : mesh["primitives"]) primitive["material"] = index;
  return index;
}

// ---------------------------------------------------------------------------------------------
// Export scenes.

GltfBuilder instancedGridScene() {
  GltfBuilder b;
  const int mesh = b.addMesh({makeGrid()}, "grid");
  b.addNode({{"name", "left"}, {"mesh", mesh}, {"translation", {-3.0, 0.0, 0.0}}});
  b.addNode({{"name", "right"}, {"mesh", mesh}, {"translation", {3.0, 0.0, 0.0}}});
  return b;
}

GltfBuilder mirroredScene() {
  GltfBuilder b;
  const int mesh = b.addMesh({makeCube(0.5f)}, "cube");
  const int grid = b.addMesh({makeGrid()}, "grid");
  b.addNode({{"name", "mirrored"}, {"mesh", mesh}, {"scale", {-1.0, 1.0, 1.0}}});
  b.addNode({{"name", "twice mirrored"},
             {"translation", {0.0, 3.0, 0.0}},
             {"scale", {-1.0, 1.0, 1.0}},
             {"children", {2}}});
  b.addNode({{"name", "child"}, {"mesh", grid}, {"scale", {1.0, 1.0, -2.0}}});
  b.addNode({{"name", "mirrored grid"},
             {"mesh", grid},
             {"translation", {4.0, 0.0, 0.0}},
             {"scale", {1.0, -1.0, 1.0}}});
  return b;
}

GltfBuilder stripsAndFansScene() {
  std::vector<MeshData> prims;
  {
    MeshData strip;  // zig-zag along +X, 6 vertices, 4 triangles
    for (int i = 0; i < 6; ++i) {
      strip.positions.push_back({0.5f * float(i / 2), 0.0f, float(i % 2)});
      strip.normals.push_back({0, 1, 0});
      strip.uv0.push_back({0.1f * float(i), 0.5f});
    }
    strip.indices = {0, 1, 2, 3, 4, 5};
    strip.mode = kModeTriangleStrip;
    prims.push_back(strip);
    MeshData stripFlat = strip;  // the same strip without indices, higher up
    for (glm::vec3& p : stripFlat.positions) p.y += 1.0f;
    stripFlat.indices.clear();
    prims.push_back(stripFlat);
  }
  {
    MeshData fan;  // centre plus a half ring, 3 triangles
    fan.positions.push_back({0, 2, 0});
    for (int i = 0; i < 4; ++i) {
      const float a = static_cast<float>(kPi) * float(i) / 3.0f;
      fan.positions.push_back({std::cos(a), 2.0f, std::sin(a)});
    }
    fan.normals.assign(5, glm::vec3(0, 1, 0));
    fan.indices = {0, 4, 3, 2, 1};
    fan.mode = kModeTriangleFan;
    prims.push_back(fan);
  }
  {
    MeshData list;  // non-indexed triangle list: 2 triangles, 6 vertices
    list.positions = {{0, 3, 0}, {0, 3, 1}, {1, 3, 0}, {1, 3, 0}, {0, 3, 1}, {1, 3, 1}};
    list.normals.assign(6, glm::vec3(0, 1, 0));
    list.uv0 = {{0, 0}, {0, 1}, {1, 0}, {1, 0}, {0, 1}, {1, 1}};
    prims.push_back(list);
  }
  {
    MeshData bare = makeGrid();  // indexed, no normals
    bare.normals.clear();
    for (glm::vec3& p : bare.positions) p.y += 4.0f;
    prims.push_back(bare);
  }
  GltfBuilder b;
  const int mesh = b.addMesh(prims, "mixed");
  b.addNode({{"mesh", mesh}, {"translation", {0.25, 0.0, 0.0}}});
  return b;
}

GltfBuilder degenerateScene() {
  MeshData m = makeQuad(2.0f);
  // A collinear triangle on three new vertices, and one with a repeated index.
  m.positions.insert(m.positions.end(), {{-1, 0, 2}, {0, 0, 2}, {1, 0, 2}});
  m.normals.insert(m.normals.end(), 3, glm::vec3(0, 1, 0));
  m.uv0.insert(m.uv0.end(), 3, glm::vec2(0.5f));
  m.indices.insert(m.indices.end(), {4, 5, 6, 1, 1, 2});
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({m}, "quad with degenerates")}});
  return b;
}

GltfBuilder texturedScene(const fs::path& textureFile, const std::vector<uint8_t>& texturePng,
                          const std::vector<uint8_t>& glowPng) {
  writeBytes(textureFile, texturePng);
  GltfBuilder b;
  const int image = b.addImage({{"uri", textureFile.filename().string()}});
  const int glowImage = b.addImage({{"uri", "data:image/png;base64," + base64Encode(glowPng)}});
  const int material =
      b.addMaterial({{"name", "textured"},
                     {"pbrMetallicRoughness",
                      {{"baseColorTexture", {{"index", b.addTexture({{"source", image}})}}}}},
                     {"emissiveTexture", {{"index", b.addTexture({{"source", glowImage}})}}},
                     {"emissiveFactor", {1.0, 1.0, 1.0}}});
  b.addNode({{"mesh", b.addMesh({makeGrid(material)}, "grid")}});
  return b;
}

void writeTwoMaterialObj(const fs::path& objPath) {
  writeText(objPath.parent_path() / "two.mtl",
            "newmtl red\nKd 0.8 0.1 0.1\n\nnewmtl blue\nKd 0.1 0.2 0.9\nd 1\n");
  writeText(objPath,
            "mtllib two.mtl\n"
            "o shapes\n"
            "v 0 0 0\nv 0 0 1\nv 1 0 1\nv 1 0 0\n"
            "v 3 0 0\nv 2.5 0 0.8\nv 3.5 0 1.5\nv 4.5 0 0.8\nv 4 0 0\n"
            "vn 0 1 0\n"
            "vt 0 0\nvt 0 1\nvt 1 1\nvt 1 0\n"
            "usemtl red\n"
            "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
            "usemtl blue\n"
            "f 5 6 7 8 9\n");
}

RichAttributesScene makeRichAttributesScene() {
  RichAttributesScene r;
  r.grid = makeGrid();
  const MeshData& grid = r.grid;
  const size_t n = grid.positions.size();
  GltfBuilder& b = r.builder;
  Json& d = b.json();
  std::vector<uint8_t>& bin = b.buffer();
  auto view = [&](const void* data, size_t size, int target, int stride) {
    while (bin.size() % 4) bin.push_back(0);
    Json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", size}};
    if (target) v["target"] = target;
    if (stride) v["byteStride"] = stride;
    const auto* p = static_cast<const uint8_t*>(data);
    bin.insert(bin.end(), p, p + size);
    d["bufferViews"].push_back(v);
    return static_cast<int>(d["bufferViews"].size() - 1);
  };
  auto accessor = [&](Json a) {
    d["accessors"].push_back(std::move(a));
    return static_cast<int>(d["accessors"].size() - 1);
  };
  // Buffer 1, a data URI: POSITION and NORMAL interleaved.
  std::vector<uint8_t> interleaved;
  for (size_t i = 0; i < n; ++i) {
    const auto* p = reinterpret_cast<const uint8_t*>(&grid.positions[i]);
    const auto* q = reinterpret_cast<const uint8_t*>(&grid.normals[i]);
    interleaved.insert(interleaved.end(), p, p + 12);
    interleaved.insert(interleaved.end(), q, q + 12);
  }
  d["buffers"] =
      Json::array({Json::object(),
                   {{"byteLength", interleaved.size()},
                    {"uri", "data:application/octet-stream;base64," + base64Encode(interleaved)}}});
  d["bufferViews"] = Json::array();
  d["accessors"] = Json::array();
  d["bufferViews"].push_back({{"buffer", 1},
                              {"byteOffset", 0},
                              {"byteLength", interleaved.size()},
                              {"byteStride", 24},
                              {"target", 34962}});
  r.position = accessor({{"bufferView", 0},
                         {"componentType", kFloat},
                         {"count", n},
                         {"type", "VEC3"},
                         {"min", {-1.0, 0.0, -1.0}},
                         {"max", {1.0, 0.5, 1.0}}});
  const int normal = accessor({{"bufferView", 0},
                               {"byteOffset", 12},
                               {"componentType", kFloat},
                               {"count", n},
                               {"type", "VEC3"}});
  // Buffer 0: indices, a sparse TEXCOORD_0, colours as normalized bytes 4 apart, a morph target.
  std::vector<uint16_t> indices(grid.indices.begin(), grid.indices.end());
  const int index = accessor({{"bufferView", view(indices.data(), indices.size() * 2, 34963, 0)},
                              {"componentType", kUnsignedShort},
                              {"count", indices.size()},
                              {"type", "SCALAR"}});
  r.uv0 = grid.uv0;
  const uint16_t sparseIndices[2] = {2, 7};
  const glm::vec2 sparseValues[2] = {{0.9f, 0.9f}, {0.8f, 0.1f}};
  const int uvBase = view(grid.uv0.data(), n * sizeof(glm::vec2), 34962, 0);
  const int sparseIndexView = view(sparseIndices, sizeof sparseIndices, 0, 0);
  const int sparseValueView = view(sparseValues, sizeof sparseValues, 0, 0);
  const int texcoord =
      accessor({{"bufferView", uvBase},
                {"componentType", kFloat},
                {"count", n},
                {"type", "VEC2"},
                {"sparse",
                 {{"count", 2},
                  {"indices", {{"bufferView", sparseIndexView}, {"componentType", kUnsignedShort}}},
                  {"values", {{"bufferView", sparseValueView}}}}}});
  r.uv0[sparseIndices[0]] = sparseValues[0];
  r.uv0[sparseIndices[1]] = sparseValues[1];
  for (size_t i = 0; i < n; ++i)
    r.colours.push_back({static_cast<uint8_t>(20 * i), static_cast<uint8_t>(255 - 20 * i),
                         static_cast<uint8_t>(7 * i), 0});
  r.colour = accessor({{"bufferView", view(r.colours.data(), n * 4, 34962, 4)},
                       {"componentType", kUnsignedByte},
                       {"normalized", true},
                       {"count", n},
                       {"type", "VEC3"}});
  for (size_t i = 0; i < n; ++i) r.moves.push_back({0.0f, 0.1f * float(i), 0.0f});
  const int target = accessor({{"bufferView", view(r.moves.data(), n * 12, 34962, 0)},
                               {"componentType", kFloat},
                               {"count", n},
                               {"type", "VEC3"},
                               {"min", {0.0, 0.0, 0.0}},
                               {"max", {0.0, r.moves.back().y, 0.0}}});
  d["buffers"][0]["byteLength"] = bin.size();
  Json primitive = {{"attributes",
                     {{"POSITION", r.position},
                      {"NORMAL", normal},
                      {"TEXCOORD_0", texcoord},
                      {"COLOR_0", r.colour}}},
                    {"indices", index}};
  primitive["targets"] = Json::array({Json{{"POSITION", target}}});
  Json mesh = {{"name", "rich"}, {"weights", {0.5}}};
  mesh["primitives"] = Json::array({primitive});
  d["meshes"] = Json::array({mesh});
  b.addNode({{"mesh", 0}, {"translation", {0.0, 1.0, 0.0}}});
  return r;
}

// ---------------------------------------------------------------------------------------------
// Light-map UVs.

glm::vec2 smoothUV(const glm::vec3& p) {
  return glm::vec2(0.5f + 0.04f * p.x + 0.01f * p.y, 0.5f + 0.04f * p.z - 0.01f * p.y);
}

LightmapUVs smoothUVs(const Scene& s) {
  LightmapUVs uvs;
  for (const glm::uvec3& t : s.triangles)
    for (int c = 0; c < 3; ++c) uvs.cornerUVs.push_back(smoothUV(s.positions[t[c]]));
  return uvs;
}

glm::vec2 cellUV(size_t cell, size_t cells, int c, glm::vec2 lo, glm::vec2 hi) {
  const size_t n = static_cast<size_t>(std::ceil(std::sqrt(double(cells))));
  const glm::vec2 size = (hi - lo) / static_cast<float>(n);
  const glm::vec2 origin = lo + size * glm::vec2(float(cell % n), float(cell / n));
  static const glm::vec2 kCorner[3] = {{0.1f, 0.1f}, {0.9f, 0.1f}, {0.1f, 0.9f}};
  return origin + size * kCorner[c];
}

LightmapUVs perTriangleUVs(const Scene& s) {
  LightmapUVs uvs;
  for (size_t t = 0; t < s.triangleCount(); ++t)
    for (int c = 0; c < 3; ++c) uvs.cornerUVs.push_back(cellUV(t, s.triangleCount(), c));
  return uvs;
}

LightmapUVs splitInstanceUVs(const Scene& s) {
  LightmapUVs uvs;
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    const PrimitiveInstance& inst = s.instances[s.triangleInstance[t]];
    for (int c = 0; c < 3; ++c) {
      if (inst.name == "left") {
        const glm::vec2 uv = smoothUV(s.positions[s.triangles[t][c]]);
        uvs.cornerUVs.push_back(glm::vec2(uv.x, 0.5f * uv.y));
      } else {
        uvs.cornerUVs.push_back(cellUV(t - inst.firstTriangle, inst.triangleCount, c,
                                       glm::vec2(0.0f, 0.5f), glm::vec2(1.0f)));
      }
    }
  }
  return uvs;
}

// ---------------------------------------------------------------------------------------------
// PNG.

namespace {

uint32_t crc32(const uint8_t* data, size_t size) {
  uint32_t crc = ~0u;
  for (size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void putBE32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 3; i >= 0; --i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

void pngChunk(std::vector<uint8_t>& out, const char* type, const std::vector<uint8_t>& data) {
  putBE32(out, static_cast<uint32_t>(data.size()));
  std::vector<uint8_t> body(type, type + 4);
  body.insert(body.end(), data.begin(), data.end());
  out.insert(out.end(), body.begin(), body.end());
  putBE32(out, crc32(body.data(), body.size()));
}

}  // namespace

std::vector<uint8_t> makePng(int width, int height, const std::vector<uint8_t>& rgba) {
  const size_t rowBytes = static_cast<size_t>(width) * 4;
  if (rgba.size() != rowBytes * static_cast<size_t>(height))
    throw std::invalid_argument("makePng: rgba does not hold width x height pixels");
  std::vector<uint8_t> raw;  // each row: filter type 0 (none), then the row's pixels
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    const auto row = rgba.begin() + static_cast<std::ptrdiff_t>(y * rowBytes);
    raw.insert(raw.end(), row, row + static_cast<std::ptrdiff_t>(rowBytes));
  }
  std::vector<uint8_t> z = {0x78, 0x01};  // zlib header, then stored blocks of at most 65535
  for (size_t at = 0; at < raw.size() || at == 0;) {
    const size_t n = std::min<size_t>(65535, raw.size() - at);
    z.push_back(at + n == raw.size() ? 1 : 0);
    z.push_back(static_cast<uint8_t>(n));
    z.push_back(static_cast<uint8_t>(n >> 8));
    z.push_back(static_cast<uint8_t>(~n));
    z.push_back(static_cast<uint8_t>(~n >> 8));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(at),
             raw.begin() + static_cast<std::ptrdiff_t>(at + n));
    at += n;
    if (raw.empty()) break;
  }
  uint32_t a = 1, b = 0;  // Adler-32
  for (uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  putBE32(z, (b << 16) | a);
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::vector<uint8_t> ihdr;
  putBE32(ihdr, static_cast<uint32_t>(width));
  putBE32(ihdr, static_cast<uint32_t>(height));
  ihdr.insert(ihdr.end(), {8, 6, 0, 0, 0});  // 8 bits, RGBA, deflate, no filter set, no interlace
  pngChunk(png, "IHDR", ihdr);
  pngChunk(png, "IDAT", z);
  pngChunk(png, "IEND", {});
  return png;
}

std::vector<uint8_t> solidPng(int width, int height, std::array<uint8_t, 4> rgba) {
  std::vector<uint8_t> pixels;
  for (int i = 0; i < width * height; ++i) pixels.insert(pixels.end(), rgba.begin(), rgba.end());
  return makePng(width, height, pixels);
}

// ---------------------------------------------------------------------------------------------
// Measuring UVs.

Scene loadBuilt(const GltfBuilder& b, const std::string& name) {
  const fs::path dir = tempDir(name);
  const fs::path path = dir / "scene.gltf";
  b.writeGltf(path);
  Scene scene = loadScene(path);
  std::error_code ec;
  fs::remove_all(dir, ec);
  return scene;
}

const char* modeName(UnwrapMode m) {
  return m == UnwrapMode::Axis ? "Axis" : "Charts";
}

glm::dvec3 corner(const Scene& s, uint32_t t, int k) {
  return glm::dvec3(s.positions[s.triangles[t][k]]);
}

double area3(const Scene& s, uint32_t t) {
  return 0.5 * glm::length(glm::cross(corner(s, t, 1) - corner(s, t, 0),
                                      corner(s, t, 2) - corner(s, t, 0)));
}

double area2(const glm::dvec2 q[3]) {
  const glm::dvec2 a = q[1] - q[0], b = q[2] - q[0];
  return 0.5 * std::abs(a.x * b.y - a.y * b.x);
}

Sigma singularValues(const glm::dvec3 p[3], const glm::dvec2 q[3]) {
  const glm::dvec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
  const double g11 = glm::dot(e1, e1), g12 = glm::dot(e1, e2), g22 = glm::dot(e2, e2);
  const double det = g11 * g22 - g12 * g12;
  const double i11 = g22 / det, i12 = -g12 / det, i22 = g11 / det;
  const glm::dvec2 d1 = q[1] - q[0], d2 = q[2] - q[0];
  // M = B Ginv B^T with B = [d1 d2].
  auto m = [&](int r, int c) {
    return d1[r] * (i11 * d1[c] + i12 * d2[c]) + d2[r] * (i12 * d1[c] + i22 * d2[c]);
  };
  const double tr = m(0, 0) + m(1, 1), dt = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
  const double root = std::sqrt(std::max(0.0, tr * tr / 4 - dt));
  Sigma s;
  s.max = std::sqrt(tr / 2 + root);
  s.min = std::sqrt(std::max(0.0, tr / 2 - root));
  return s;
}

int pageOf(const Atlas& a, uint32_t t) {
  return a.uvs.trianglePage.empty() ? 0 : a.uvs.trianglePage[t];
}

void atlasTexels(const Atlas& a, uint32_t t, glm::dvec2 q[3]) {
  const PageSize& ps = a.pages.at(static_cast<size_t>(pageOf(a, t)));
  for (int k = 0; k < 3; ++k)
    q[k] = glm::dvec2(a.uvs.cornerUVs[3 * t + k]) * glm::dvec2(ps.width, ps.height);
}

// ---------------------------------------------------------------------------------------------
// Files.

fs::path tempDir(const std::string& testName) {
  static std::atomic<int> counter{0};
  std::string safe;
  for (char c : testName) safe.push_back(std::isalnum(static_cast<unsigned char>(c)) ? c : '_');
  fs::path dir =
      fs::temp_directory_path() / ("lightbake_test_" + safe + "_" + std::to_string(::getpid()) +
                                   "_" + std::to_string(counter++));
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  return dir;
}

void removeTempDirUnlessFailed(const fs::path& dir, bool failed) {
  if (failed) {
    std::cout << "[  kept    ] " << dir.string() << "\n";
  } else {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error("cannot write " + path.string());
  f.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

void writeBytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error("cannot write " + path.string());
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

std::vector<uint8_t> readBytes(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path.string());
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

std::string base64Encode(const std::vector<uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    uint32_t v = (uint32_t(bytes[i]) << 16) | (uint32_t(bytes[i + 1]) << 8) | bytes[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    uint32_t v = uint32_t(bytes[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    uint32_t v = (uint32_t(bytes[i]) << 16) | (uint32_t(bytes[i + 1]) << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

}  // namespace lightbake::test

#include "test_scenes.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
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

GltfBuilder makeQuadScene() {
  GltfBuilder b;
  int mesh = b.addMesh({makeQuad()}, "quad");
  b.addNode({{"mesh", mesh}, {"name", "quad"}});
  return b;
}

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

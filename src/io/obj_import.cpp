// OBJ + MTL import through tinyobjloader. Polygons are kept whole by the loader (their corner
// counts mended where it cuts them) and triangulated here, so that every triangle of an n-gon
// carries the n-gon's surface ID.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>
#include <type_traits>
#include <unordered_map>

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include <lightbake/error.h>

#include "core/file_util.h"
#include "core/image.h"
#include "core/paths.h"
#include "io/import_internal.h"

namespace lightbake {
namespace fs = std::filesystem;

namespace {

// tinyobjloader keeps a face's corner count in one byte, so a face of more corners loses the
// rest to the faces after it. The pre-scan notes each such face; matchFaceCorners puts the count
// back. Above kMaxPolygonCorners ear clipping (cubic at worst) would take too long: refused.
constexpr std::size_t kReaderMaxCorners = 255;
constexpr std::size_t kMaxPolygonCorners = 4096;

struct LargeFace {
  std::size_t ordinal;  // among the file's faces of 3 corners or more, in file order
  std::size_t line;
  std::size_t corners;
  long long firstVertex;  // 0-based, as the reader resolves it
};

struct ObjScan {
  std::size_t faces = 0;        // faces of 3 corners or more (the ones the reader keeps)
  std::size_t corners = 0;      // of those faces
  std::size_t vertexLines = 0;  // v, vt and vn
  std::vector<LargeFace> large;
};

// tinyobjloader's split of an mtllib line: spaces separate names, a backslash escapes.
std::vector<std::string> readerMtllibNames(const std::string& rest) {
  std::vector<std::string> names;
  std::string token;
  bool escaping = false;
  for (const char ch : rest) {
    if (!escaping && ch == '\\') {
      escaping = true;
      continue;
    }
    if (!escaping && ch == ' ') {
      if (!token.empty()) names.push_back(token);
      token.clear();
      continue;
    }
    escaping = false;
    token += ch;
  }
  if (!token.empty()) names.push_back(token);
  return names;
}

// Every name an mtllib line may open, split as the reader splits it and at any whitespace, must
// stay inside the model's folder once symlinks are followed.
void checkMtllib(const std::string& rest, const fs::path& folder, const std::string& file,
                 std::size_t lineNo) {
  std::vector<std::string> names = readerMtllibNames(rest.empty() ? rest : rest.substr(1));
  std::istringstream words(rest);
  for (std::string name; words >> name;) names.push_back(name);
  for (const std::string& name : names) {
    if (!isSafeRelativeUri(name))
      throw Error(
          fmt::format("{}: line {}: mtllib \"{}\" is absolute or points outside the "
                      "model's folder; refused",
                      file, lineNo, name));
    const fs::path resolved = resolveAgainstFolder(folder, name);
    if (!liesInsideFolder(folder, resolved))
      throw Error(fmt::format(
          "{}: line {}: mtllib \"{}\" resolves to '{}', outside the model's folder '{}' "
          "(symlinks are followed); refused",
          file, lineNo, name, resolved.string(), folder.string()));
  }
}

// Counts the corners of a face line ("f" and its blank removed) as the reader does; notes it in
// `scan` when the reader would lose some.
void scanFace(const std::string& corners, std::size_t vertexCount, std::size_t lineNo,
              const std::string& file, ObjScan& scan) {
  std::size_t count = 0, i = 0;
  const std::size_t end = std::min(corners.size(), corners.find('\0'));
  while (true) {
    i = corners.find_first_not_of(" \t", i);
    if (i >= end) break;
    ++count;
    i = corners.find_first_of(" \t", i);
  }
  if (count < 3) return;
  if (count > kReaderMaxCorners) {
    if (count > kMaxPolygonCorners)
      throw Error(
          fmt::format("{}: line {}: a face of {} corners, more than the {} lightbake "
                      "reads; split it into smaller faces",
                      file, lineNo, count, kMaxPolygonCorners));
    const long long index = std::atoll(corners.c_str() + corners.find_first_not_of(" \t"));
    const long long first = index > 0 ? index - 1 : static_cast<long long>(vertexCount) + index;
    scan.large.push_back({scan.faces, lineNo, count, first});
  }
  ++scan.faces;
  scan.corners += count;
}

// tinyobjloader converts a vertex weight's joint number to int unchecked (undefined past int's
// range); lightbake reads no weights, but the reader parses them all the same.
void checkVertexWeights(const std::string& rest, const std::string& file, std::size_t lineNo) {
  std::istringstream tokens(rest);
  for (std::string token; tokens >> token;) {
    char* end = nullptr;
    const double value = std::strtod(token.c_str(), &end);
    if (end != token.c_str() && !(std::abs(value) < 2147483647.0))
      throw Error(fmt::format("{}: line {}: vertex weight line (vw) holds {}, out of range", file,
                              lineNo, token));
  }
}

// tinyobjloader reads "nan" or garbage as 0 and never says so, opens mtllib files wherever they
// point and cuts faces of more than 255 corners; a quick scan of our own catches all three, with
// line numbers.
ObjScan prescanObj(const fs::path& path, const fs::path& folder) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: file not found", path.string()));
  ObjScan scan;
  std::string fileLine;
  std::size_t lineNo = 0, vertexCount = 0;
  while (std::getline(in, fileLine)) {
    ++lineNo;
    // The reader also ends a line at a lone carriage return.
    std::istringstream pieces(fileLine);
    for (std::string line; std::getline(pieces, line, '\r');) {
      std::size_t i = line.find_first_not_of(" \t");
      if (i == std::string::npos) continue;
      if (line.compare(i, 2, "v ") == 0 || line.compare(i, 2, "v\t") == 0) {
        ++vertexCount;
        ++scan.vertexLines;
        const char* p = line.c_str() + i + 2;
        for (int k = 0; k < 3; ++k) {
          char* end = nullptr;
          const double value = std::strtod(p, &end);
          if (end == p || !std::isfinite(value))
            throw Error(fmt::format("{}: line {}: vertex position is not a finite number: \"{}\"",
                                    path.string(), lineNo, line));
          p = end;
        }
      } else if (line.compare(i, 3, "vw ") == 0) {
        checkVertexWeights(line.substr(i + 3), path.string(), lineNo);
      } else if (line.compare(i, 3, "vt ") == 0 || line.compare(i, 3, "vn ") == 0) {
        ++scan.vertexLines;
      } else if (line.compare(i, 2, "f ") == 0 || line.compare(i, 2, "f\t") == 0) {
        scanFace(line.substr(i + 2), vertexCount, lineNo, path.string(), scan);
      } else if (line.compare(i, 6, "mtllib") == 0) {
        checkMtllib(line.substr(i + 6), folder, path.string(), lineNo);
      }
    }
  }
  return scan;
}

// The true corner count of every face of every shape: the reader's counts, with those of the
// faces it cut put back. Each such face is checked to be where the scan saw it (its count modulo
// 256, its first corner); if not, it is refused rather than read wrong.
std::vector<std::vector<std::size_t>> matchFaceCorners(const std::vector<tinyobj::shape_t>& shapes,
                                                       const ObjScan& scan,
                                                       const std::string& file) {
  std::vector<std::vector<std::size_t>> corners(shapes.size());
  std::size_t ordinal = 0, next = 0;
  bool matched = true;
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    const tinyobj::mesh_t& mesh = shapes[s].mesh;
    std::size_t start = 0;
    for (const auto stored : mesh.num_face_vertices) {
      std::size_t count = stored;
      if (next < scan.large.size() && scan.large[next].ordinal == ordinal) {
        const LargeFace& face = scan.large[next++];
        // The reader's count is the true one cut to its type (one byte in tinyobjloader 2.0).
        using Stored = std::decay_t<decltype(stored)>;
        matched = matched && stored == static_cast<Stored>(face.corners) &&
                  start + face.corners <= mesh.indices.size() &&
                  mesh.indices[start].vertex_index == face.firstVertex;
        count = face.corners;
      }
      corners[s].push_back(count);
      start += count;
      ++ordinal;
    }
    matched = matched && start == mesh.indices.size();
  }
  if (!scan.large.empty() && (!matched || next != scan.large.size() || ordinal != scan.faces))
    throw Error(
        fmt::format("{}: line {}: a face of {} corners that lightbake could not read "
                    "whole; split it into faces of at most {} corners",
                    file, scan.large.front().line, scan.large.front().corners, kReaderMaxCorners));
  return corners;
}

// Ear clipping (Meisters, "Polygons have ears", 1975) in the polygon's dominant plane, the one
// Newell's normal (the sum over edges of the areas projected on each axis plane) faces most;
// falls back to a fan when the polygon is too broken to clip (self-intersecting, collinear).
std::vector<glm::uvec3> triangulate(const std::vector<glm::vec3>& p) {
  const std::size_t n = p.size();
  std::vector<glm::uvec3> out;
  if (n < 3) return out;
  if (n == 3) return {glm::uvec3(0, 1, 2)};
  glm::dvec3 normal(0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 a(p[i]), b(p[(i + 1) % n]);
    normal +=
        glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
  }
  const glm::dvec3 an = glm::abs(normal);
  const int drop = an.x >= an.y && an.x >= an.z ? 0 : (an.y >= an.z ? 1 : 2);
  const int ax = (drop + 1) % 3, ay = (drop + 2) % 3;
  const double sign = normal[drop] >= 0 ? 1.0 : -1.0;
  std::vector<glm::dvec2> q(n);
  for (std::size_t i = 0; i < n; ++i) q[i] = glm::dvec2(p[i][ax], p[i][ay] * sign);
  auto cross = [](const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b) {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
  };
  std::vector<std::uint32_t> ring(n);
  for (std::size_t i = 0; i < n; ++i) ring[i] = static_cast<std::uint32_t>(i);
  std::size_t guard = 0;
  while (ring.size() > 3 && guard < n * n) {
    bool clipped = false;
    for (std::size_t i = 0; i < ring.size(); ++i, ++guard) {
      const std::uint32_t a = ring[(i + ring.size() - 1) % ring.size()], b = ring[i],
                          c = ring[(i + 1) % ring.size()];
      if (cross(q[a], q[b], q[c]) <= 0) continue;  // reflex or flat corner
      bool inside = false;
      for (std::uint32_t v : ring) {
        if (v == a || v == b || v == c) continue;
        if (cross(q[a], q[b], q[v]) >= 0 && cross(q[b], q[c], q[v]) >= 0 &&
            cross(q[c], q[a], q[v]) >= 0) {
          inside = true;
          break;
        }
      }
      if (inside) continue;
      out.emplace_back(a, b, c);
      ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
      break;
    }
    if (!clipped) break;
  }
  if (ring.size() == 3) {
    out.emplace_back(ring[0], ring[1], ring[2]);
    return out;
  }
  out.clear();
  for (std::uint32_t i = 1; i + 1 < n; ++i) out.emplace_back(0, i, i + 1);
  return out;
}

// Parses the file with tinyobjloader, polygons whole and materials read from beside it.
void readObj(const fs::path& path, tinyobj::ObjReader& reader) {
  tinyobj::ObjReaderConfig config;
  config.triangulate = false;  // we keep polygons whole
  config.vertex_color = false;
  config.mtl_search_path = path.parent_path().string();
  if (!reader.ParseFromFile(path.string(), config)) {
    std::string err = reader.Error();
    while (!err.empty() && err.back() == '\n') err.pop_back();
    throw Error(fmt::format("{}: {}", path.string(), err.empty() ? "cannot be read as OBJ" : err));
  }
}

// The textures the materials name, each read once: decoded into the scene, kept encoded for the
// document that export writes back.
class ObjTextures {
 public:
  ObjTextures(const fs::path& folder, Scene& scene, const LoadOptions& options,
              MemoryBudget& budget)
      : folder_(folder), scene_(scene), options_(options), budget_(budget) {}

  // The scene image of texture `name` (relative to the model's folder), or -1 when it is absent,
  // unreadable or outside the folder (with a warning naming `material`).
  int load(const std::string& name, const std::string& material) {
    if (name.empty()) return -1;
    if (auto it = imageByName_.find(name); it != imageByName_.end()) return it->second;
    int index = -1;
    if (!isSafeRelativeUri(name)) {
      scene_.warnings.push_back(fmt::format(
          "material \"{}\": texture \"{}\" is absolute or outside the model's folder; ignored",
          material, name));
    } else {
      index = loadInside(name, material);
    }
    imageByName_[name] = index;
    return index;
  }

  std::vector<std::vector<std::uint8_t>>& bytes() { return bytes_; }
  const std::vector<std::string>& uris() const { return uris_; }

 private:
  // load() for a name that passed the name check: the file it resolves to, symlinks followed,
  // must lie inside the folder too.
  int loadInside(const std::string& name, const std::string& material) {
    const fs::path resolved = resolveAgainstFolder(folder_, name);
    int index = -1;
    if (!liesInsideFolder(folder_, resolved)) {
      scene_.warnings.push_back(fmt::format(
          "material \"{}\": texture \"{}\" resolves to '{}', outside the model's folder '{}' "
          "(symlinks are followed); ignored",
          material, name, resolved.string(), folder_.string()));
    } else {
      Image image;
      image.name = name;
      std::vector<std::uint8_t> bytes;
      std::string why;
      const std::string what = fmt::format("material \"{}\": texture \"{}\"", material, name);
      std::error_code ec;
      if (const auto size = fs::file_size(resolved, ec); !ec)
        budget_.charge(size, what + ", encoded");  // kept for export
      try {
        bytes = readFileBytes(resolved);
      } catch (const Error& e) {
        why = "not found";
      }
      if (bytes.empty() && why.empty()) why = "empty image data";
      // A texture past the budget is an Error, which goes on up.
      if (!bytes.empty() && !decodeTexture(bytes.data(), bytes.size(), what, options_, budget_,
                                           image, why, scene_.warnings))
        bytes.clear();
      if (bytes.empty()) {
        scene_.warnings.push_back(fmt::format(
            "material \"{}\": texture \"{}\" {}; using its colour", material, name, why));
      } else {
        index = static_cast<int>(scene_.images.size());
        scene_.images.push_back(std::move(image));
        bytes_.push_back(std::move(bytes));
        uris_.push_back(name);
      }
    }
    return index;
  }

  fs::path folder_;  // canonical
  Scene& scene_;
  const LoadOptions& options_;
  MemoryBudget& budget_;
  std::vector<std::vector<std::uint8_t>> bytes_;  // per scene image, as read
  std::vector<std::string> uris_;                 // per scene image
  std::map<std::string, int> imageByName_;
};

// The MTL materials as glTF materials, in the file's order (OBJ material ID = scene material).
void convertMaterials(const std::vector<tinyobj::material_t>& materials, const std::string& file,
                      ObjTextures& textures, Scene& scene) {
  for (const tinyobj::material_t& m : materials) {
    Material out;
    out.name = m.name;
    const glm::vec4 given(m.diffuse[0], m.diffuse[1], m.diffuse[2], m.dissolve);
    const glm::vec3 givenKe(m.emission[0], m.emission[1], m.emission[2]);
    if (!std::isfinite(given.x + given.y + given.z + given.w + givenKe.x + givenKe.y + givenKe.z))
      throw Error(fmt::format("{}: material \"{}\" has a non-finite colour", file, m.name));
    // glTF's ranges, which the exported file must keep: base colour and alpha in [0, 1],
    // emission at least 0. MTL has no such rule; out-of-range values are clamped, with a warning.
    out.baseColorFactor = glm::clamp(given, glm::vec4(0.0f), glm::vec4(1.0f));
    const glm::vec3 ke = glm::max(givenKe, glm::vec3(0.0f));
    if (out.baseColorFactor != given || ke != givenKe)
      scene.warnings.push_back(fmt::format(
          "material \"{}\": Kd {} {} {}, d {}, Ke {} {} {} clamped to Kd and d in [0, 1], Ke at "
          "least 0",
          m.name, given.x, given.y, given.z, given.w, givenKe.x, givenKe.y, givenKe.z));
    if (out.baseColorFactor.a < 1.0f) out.alphaMode = AlphaMode::Blend;
    const float peak = std::max({ke.x, ke.y, ke.z});
    // glTF factors stop at 1; brighter emission goes into KHR_materials_emissive_strength.
    out.emissiveStrength = peak > 1.0f ? peak : 1.0f;
    out.emissiveFactor = ke / out.emissiveStrength;
    out.baseColorTexture.image = textures.load(m.diffuse_texname, m.name);
    out.emissiveTexture.image = textures.load(m.emissive_texname, m.name);
    out.sourceMaterial = static_cast<int>(scene.materials.size());
    scene.materials.push_back(out);
  }
}

// A face corner's (position, texture coordinate, normal) indices.
using CornerKey = std::array<int, 3>;

std::size_t cornerKeyHash(const CornerKey& k) {
  std::uint64_t h = static_cast<std::uint32_t>(k[0]);
  h = h * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint32_t>(k[1]);
  h = h * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint32_t>(k[2]);
  return static_cast<std::size_t>(h ^ (h >> 29));
}

// Turns the groups' faces into primitive instances: one per (group, material), vertices shared
// within it where the file shares (position, texcoord, normal) triples, each polygon one surface.
class ObjShapes {
 public:
  ObjShapes(const tinyobj::attrib_t& attrib, std::string file, Scene& scene)
      : attrib_(attrib), file_(std::move(file)), scene_(scene) {}

  // `corners`: every face's corner count, per shape (from matchFaceCorners).
  void add(const std::vector<tinyobj::shape_t>& shapes,
           const std::vector<std::vector<std::size_t>>& corners) {
    for (std::size_t s = 0; s < shapes.size(); ++s) {
      const tinyobj::mesh_t& mesh = shapes[s].mesh;
      std::map<int, std::vector<std::size_t>> facesByMaterial;  // face index lists, ordered
      std::vector<std::size_t> faceStart(mesh.num_face_vertices.size() + 1, 0);
      for (std::size_t f = 0; f < mesh.num_face_vertices.size(); ++f) {
        faceStart[f + 1] = faceStart[f] + corners[s][f];
        const int m = f < mesh.material_ids.size() ? mesh.material_ids[f] : -1;
        facesByMaterial[m].push_back(f);
      }
      int primitive = 0;
      for (const auto& [objMaterial, faces] : facesByMaterial)
        if (addInstance(shapes[s], s, primitive, material(objMaterial), faces, faceStart))
          ++primitive;
    }
  }

 private:
  // The scene material of OBJ material ID `objMaterial`; a "default" one for faces without.
  std::uint32_t material(int objMaterial) {
    if (objMaterial >= 0 && static_cast<std::size_t>(objMaterial) < scene_.materials.size())
      return static_cast<std::uint32_t>(objMaterial);
    if (defaultMaterial_ < 0) {
      Material m;
      m.name = "default";
      m.baseColorFactor = glm::vec4(glm::vec3(kDefaultAlbedo), 1.0f);
      defaultMaterial_ = static_cast<int>(scene_.materials.size());
      m.sourceMaterial = defaultMaterial_;
      scene_.materials.push_back(m);
    }
    return static_cast<std::uint32_t>(defaultMaterial_);
  }

  // The instance of `faces` of group `shape`; false (nothing added) when they make no triangle.
  bool addInstance(const tinyobj::shape_t& shape, std::size_t s, int primitive,
                   std::uint32_t material, const std::vector<std::size_t>& faces,
                   const std::vector<std::size_t>& faceStart) {
    PrimitiveInstance inst;
    inst.name = shape.name;
    inst.node = static_cast<int>(s);
    inst.mesh = static_cast<int>(s);
    inst.primitive = primitive;
    inst.firstVertex = static_cast<std::uint32_t>(scene_.positions.size());
    inst.firstTriangle = static_cast<std::uint32_t>(scene_.triangles.size());
    const auto instanceIndex = static_cast<std::uint32_t>(scene_.instances.size());
    // Corners with a normal share a scene vertex with every corner of the same (position, UV,
    // normal); corners without one are flat-shaded, shared only within their own face.
    std::unordered_map<CornerKey, std::uint32_t, std::size_t (*)(const CornerKey&)> shared(
        64, &cornerKeyHash);
    std::vector<std::pair<CornerKey, std::uint32_t>> flat;  // this face's
    std::vector<std::uint32_t> corners;
    std::vector<glm::vec3> points;
    for (std::size_t f : faces) {
      corners.clear();
      points.clear();
      flat.clear();
      for (std::size_t k = faceStart[f]; k < faceStart[f + 1]; ++k) {
        const tinyobj::index_t idx = shape.mesh.indices[k];
        checkCorner(idx, shape.name, f);
        const CornerKey key{idx.vertex_index, idx.texcoord_index, idx.normal_index};
        const auto next = static_cast<std::uint32_t>(scene_.positions.size());
        std::uint32_t vertex = next;
        if (idx.normal_index >= 0) {
          vertex = shared.emplace(key, next).first->second;
        } else {
          const auto it = std::find_if(flat.begin(), flat.end(),
                                       [&](const auto& entry) { return entry.first == key; });
          if (it != flat.end())
            vertex = it->second;
          else
            flat.emplace_back(key, next);
        }
        const std::size_t v = static_cast<std::size_t>(idx.vertex_index);
        const glm::vec3 position(attrib_.vertices[3 * v], attrib_.vertices[3 * v + 1],
                                 attrib_.vertices[3 * v + 2]);
        if (vertex == next) addVertex(idx, position, inst.firstVertex);
        corners.push_back(vertex);
        points.push_back(position);
      }
      for (const glm::uvec3& t : triangulate(points)) {
        scene_.triangles.emplace_back(corners[t.x], corners[t.y], corners[t.z]);
        scene_.triangleMaterial.push_back(material);
        scene_.triangleInstance.push_back(instanceIndex);
        scene_.triangleSurface.push_back(surface_);
      }
      if (points.size() >= 3) ++surface_;
    }
    inst.vertexCount = static_cast<std::uint32_t>(scene_.positions.size()) - inst.firstVertex;
    inst.sourceVertexCount = inst.vertexCount;
    inst.triangleCount = static_cast<std::uint32_t>(scene_.triangles.size()) - inst.firstTriangle;
    if (inst.triangleCount == 0) return false;
    scene_.instances.push_back(inst);
    return true;
  }

  // Every index of a face corner must name an element the file has.
  void checkCorner(const tinyobj::index_t& idx, const std::string& group, std::size_t f) const {
    const std::size_t positionCount = attrib_.vertices.size() / 3;
    const std::size_t normalCount = attrib_.normals.size() / 3;
    const std::size_t texcoordCount = attrib_.texcoords.size() / 2;
    // Below 0 after the reader's conversion: index 0, a relative index reaching before the first
    // vertex, or one past int's range (the number itself is lost by then).
    if (idx.vertex_index < 0)
      throw Error(fmt::format(
          "{}: group \"{}\" face {} has a vertex index out of range (0, before the first "
          "vertex, or too large); the file has {} vertices",
          file_, group, f + 1, positionCount));
    if (static_cast<std::size_t>(idx.vertex_index) >= positionCount)
      throw Error(
          fmt::format("{}: group \"{}\" face {} refers to vertex {}, but the file has {} vertices",
                      file_, group, f + 1, idx.vertex_index + 1, positionCount));
    if (idx.normal_index >= 0 && static_cast<std::size_t>(idx.normal_index) >= normalCount)
      throw Error(
          fmt::format("{}: group \"{}\" face {} refers to normal {}, but the file has {} normals",
                      file_, group, f + 1, idx.normal_index + 1, normalCount));
    if (idx.texcoord_index >= 0 && static_cast<std::size_t>(idx.texcoord_index) >= texcoordCount)
      throw Error(
          fmt::format("{}: group \"{}\" face {} refers to texture coordinate {}, but the file "
                      "has {}",
                      file_, group, f + 1, idx.texcoord_index + 1, texcoordCount));
  }

  // A new scene vertex for a face corner: its position, its unit normal (zero where the file has
  // none or a broken one: finishScene makes one), its UV with v turned to glTF's direction.
  void addVertex(const tinyobj::index_t& idx, const glm::vec3& position,
                 std::uint32_t firstVertex) {
    scene_.positions.push_back(position);
    glm::vec3 normal(0.0f);
    if (idx.normal_index >= 0) {
      const std::size_t ni = static_cast<std::size_t>(idx.normal_index);
      const glm::vec3 raw(attrib_.normals[3 * ni], attrib_.normals[3 * ni + 1],
                          attrib_.normals[3 * ni + 2]);
      const float len = glm::length(raw);
      if (std::isfinite(len) && len > 0)
        normal = raw / len;
      else
        ++scene_.stats.repairedNormals;
    }
    scene_.normals.push_back(normal);
    glm::vec2 uv(0.0f);
    if (idx.texcoord_index >= 0) {
      const std::size_t ti = static_cast<std::size_t>(idx.texcoord_index);
      // OBJ's v runs up, glTF's down.
      uv = glm::vec2(attrib_.texcoords[2 * ti], 1.0f - attrib_.texcoords[2 * ti + 1]);
      if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) {
        uv = glm::vec2(0.0f);
        ++scene_.stats.repairedTexcoords;
      }
    }
    scene_.texcoords0.push_back(uv);
    scene_.sourceVertex.push_back(static_cast<std::uint32_t>(scene_.positions.size() - 1) -
                                  firstVertex);
  }

  const tinyobj::attrib_t& attrib_;
  std::string file_;
  Scene& scene_;
  int defaultMaterial_ = -1;
  std::uint32_t surface_ = 0;  // the next polygon's surface ID
};

}  // namespace

// What reading an OBJ takes at its peak, from the counts the scan found: tinyobjloader's
// arrays and its per-face lists, then the scene (a vertex per corner where normals are absent).
// Measured peaks lie between 0.3x and 1.0x this (docs/ALGORITHMS.md, "Memory budgets").
std::uint64_t objReadBytes(const ObjScan& scan) {
  constexpr std::uint64_t kPerCorner = 150, kPerFace = 60, kPerVertexLine = 64;
  return saturatingAdd(saturatingMultiply(kPerCorner, scan.corners),
                       saturatingAdd(saturatingMultiply(kPerFace, scan.faces),
                                     saturatingMultiply(kPerVertexLine, scan.vertexLines)));
}

Scene importObj(const fs::path& path, const LoadOptions& options, MemoryBudget& budget) {
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(fmt::format("{}: file not found", file));
  const fs::path folder = canonicalModelFolder(path);
  const ObjScan scan = prescanObj(path, folder);
  if (scan.corners - 2 * scan.faces > std::numeric_limits<std::uint32_t>::max() ||
      scan.corners > std::numeric_limits<std::uint32_t>::max())
    throw Error(
        fmt::format("{}: {} faces of {} corners in all: more triangles or vertices than "
                    "the {} lightbake holds",
                    file, scan.faces, scan.corners, std::numeric_limits<std::uint32_t>::max()));
  budget.charge(objReadBytes(scan),
                fmt::format("{}: reading {} faces ({} corners) and {} vertex lines", file,
                            scan.faces, scan.corners, scan.vertexLines));
  tinyobj::ObjReader reader;
  readObj(path, reader);
  const auto corners = matchFaceCorners(reader.GetShapes(), scan, file);

  Scene scene;
  scene.sourcePath = file;
  std::istringstream warnings(reader.Warning());
  for (std::string w; std::getline(warnings, w);)
    if (!w.empty()) scene.warnings.push_back(w);
  ObjTextures textures(folder, scene, options, budget);
  convertMaterials(reader.GetMaterials(), file, textures, scene);
  ObjShapes(reader.GetAttrib(), file, scene).add(reader.GetShapes(), corners);
  assignSurfaces(scene, /*keepExisting=*/true);
  finishScene(scene);
  // After finishScene, so that the document carries the generated normals.
  scene.source = documentFromScene(scene, std::move(textures.bytes()), textures.uris());
  return scene;
}

}  // namespace lightbake

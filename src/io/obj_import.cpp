// OBJ + MTL import through tinyobjloader. Polygons are kept whole by the loader and
// triangulated here, so that every triangle of an n-gon carries the n-gon's surface ID.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include <lightbake/error.h>

#include "core/file_util.h"
#include "core/image.h"
#include "io/import_internal.h"

namespace lightbake {
namespace fs = std::filesystem;

namespace {

// tinyobjloader reads "nan" or garbage as 0 and never says so, and it opens mtllib files
// wherever they point; a quick scan of our own catches both, with line numbers.
void prescanObj(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: file not found", path.string()));
  std::string line;
  std::size_t lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    std::size_t i = line.find_first_not_of(" \t");
    if (i == std::string::npos) continue;
    if (line.compare(i, 2, "v ") == 0 || line.compare(i, 2, "v\t") == 0) {
      const char* p = line.c_str() + i + 2;
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        const double value = std::strtod(p, &end);
        if (end == p || !std::isfinite(value))
          throw Error(fmt::format("{}: line {}: vertex position is not a finite number: \"{}\"",
                                  path.string(), lineNo, line));
        p = end;
      }
    } else if (line.compare(i, 6, "mtllib") == 0) {
      std::istringstream names(line.substr(i + 6));
      std::string name;
      while (names >> name)
        if (!isSafeRelativeUri(name))
          throw Error(
              fmt::format("{}: line {}: mtllib \"{}\" is absolute or points outside the "
                          "model's folder; refused",
                          path.string(), lineNo, name));
    }
  }
}

// Ear clipping in the polygon's dominant plane (Newell normal); falls back to a fan when the
// polygon is too broken to clip (self-intersecting, collinear).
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

}  // namespace

Scene importObj(const fs::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(fmt::format("{}: file not found", file));
  prescanObj(path);

  tinyobj::ObjReaderConfig config;
  config.triangulate = false;  // we keep polygons whole
  config.vertex_color = false;
  config.mtl_search_path = path.parent_path().string();
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(file, config)) {
    std::string err = reader.Error();
    while (!err.empty() && err.back() == '\n') err.pop_back();
    throw Error(fmt::format("{}: {}", file, err.empty() ? "cannot be read as OBJ" : err));
  }
  Scene scene;
  scene.sourcePath = file;
  std::istringstream warnings(reader.Warning());
  for (std::string w; std::getline(warnings, w);)
    if (!w.empty()) scene.warnings.push_back(w);

  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const std::size_t positionCount = attrib.vertices.size() / 3;
  const std::size_t normalCount = attrib.normals.size() / 3;
  const std::size_t texcoordCount = attrib.texcoords.size() / 2;

  // Materials and their textures.
  std::vector<std::vector<std::uint8_t>> imageBytes;
  std::vector<std::string> imageUris;
  std::map<std::string, int> imageByName;
  auto loadTexture = [&](const std::string& name, const std::string& material) -> int {
    if (name.empty()) return -1;
    if (auto it = imageByName.find(name); it != imageByName.end()) return it->second;
    int index = -1;
    if (!isSafeRelativeUri(name)) {
      scene.warnings.push_back(fmt::format(
          "material \"{}\": texture \"{}\" is absolute or outside the model's folder; ignored",
          material, name));
    } else {
      Image image;
      image.name = name;
      std::vector<std::uint8_t> bytes;
      std::string why;
      try {
        bytes = readFileBytes(path.parent_path() / name);
        if (!decodeImage(bytes.data(), bytes.size(), image, why)) bytes.clear();
      } catch (const Error& e) {
        why = "not found";
      }
      if (bytes.empty()) {
        scene.warnings.push_back(fmt::format("material \"{}\": texture \"{}\" {}; using its colour",
                                             material, name, why));
      } else {
        index = static_cast<int>(scene.images.size());
        scene.images.push_back(std::move(image));
        imageBytes.push_back(std::move(bytes));
        imageUris.push_back(name);
      }
    }
    imageByName[name] = index;
    return index;
  };
  for (const tinyobj::material_t& m : reader.GetMaterials()) {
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
    out.baseColorTexture.image = loadTexture(m.diffuse_texname, m.name);
    out.emissiveTexture.image = loadTexture(m.emissive_texname, m.name);
    out.sourceMaterial = static_cast<int>(scene.materials.size());
    scene.materials.push_back(out);
  }
  int defaultMaterial = -1;

  // One primitive instance per (group, material); vertices shared within the instance where the
  // file shares (position, texcoord, normal) triples.
  std::uint32_t surface = 0;
  const auto& shapes = reader.GetShapes();
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    const tinyobj::mesh_t& mesh = shapes[s].mesh;
    std::map<int, std::vector<std::size_t>> facesByMaterial;  // face index lists, ordered
    std::vector<std::size_t> faceStart(mesh.num_face_vertices.size() + 1, 0);
    for (std::size_t f = 0; f < mesh.num_face_vertices.size(); ++f) {
      faceStart[f + 1] = faceStart[f] + mesh.num_face_vertices[f];
      const int m = f < mesh.material_ids.size() ? mesh.material_ids[f] : -1;
      facesByMaterial[m].push_back(f);
    }
    int primitive = 0;
    for (const auto& [objMaterial, faces] : facesByMaterial) {
      std::uint32_t material;
      if (objMaterial >= 0 && static_cast<std::size_t>(objMaterial) < scene.materials.size()) {
        material = static_cast<std::uint32_t>(objMaterial);
      } else {
        if (defaultMaterial < 0) {
          Material m;
          m.name = "default";
          defaultMaterial = static_cast<int>(scene.materials.size());
          m.sourceMaterial = defaultMaterial;
          scene.materials.push_back(m);
        }
        material = static_cast<std::uint32_t>(defaultMaterial);
      }
      PrimitiveInstance inst;
      inst.name = shapes[s].name;
      inst.node = static_cast<int>(s);
      inst.mesh = static_cast<int>(s);
      inst.primitive = primitive;
      inst.firstVertex = static_cast<std::uint32_t>(scene.positions.size());
      inst.firstTriangle = static_cast<std::uint32_t>(scene.triangles.size());
      const auto instanceIndex = static_cast<std::uint32_t>(scene.instances.size());
      std::map<std::tuple<int, int, int, std::size_t>, std::uint32_t> vertexOf;
      for (std::size_t f : faces) {
        std::vector<std::uint32_t> corners;
        std::vector<glm::vec3> points;
        for (std::size_t k = faceStart[f]; k < faceStart[f + 1]; ++k) {
          const tinyobj::index_t idx = mesh.indices[k];
          // Below 0 after the reader's conversion: index 0, a relative index reaching before
          // the first vertex, or one past int's range (the number itself is lost by then).
          if (idx.vertex_index < 0)
            throw Error(fmt::format(
                "{}: group \"{}\" face {} has a vertex index out of range (0, before the first "
                "vertex, or too large); the file has {} vertices",
                file, shapes[s].name, f + 1, positionCount));
          if (static_cast<std::size_t>(idx.vertex_index) >= positionCount)
            throw Error(
                fmt::format("{}: group \"{}\" face {} refers to vertex {}, but the file has "
                            "{} vertices",
                            file, shapes[s].name, f + 1, idx.vertex_index + 1, positionCount));
          if (idx.normal_index >= 0 && static_cast<std::size_t>(idx.normal_index) >= normalCount)
            throw Error(
                fmt::format("{}: group \"{}\" face {} refers to normal {}, but the file has "
                            "{} normals",
                            file, shapes[s].name, f + 1, idx.normal_index + 1, normalCount));
          if (idx.texcoord_index >= 0 &&
              static_cast<std::size_t>(idx.texcoord_index) >= texcoordCount)
            throw Error(
                fmt::format("{}: group \"{}\" face {} refers to texture coordinate {}, but "
                            "the file has {}",
                            file, shapes[s].name, f + 1, idx.texcoord_index + 1, texcoordCount));
          // Without a normal the face is flat-shaded, so its corners are not shared with others.
          const std::size_t owner = idx.normal_index < 0 ? f + 1 : 0;
          const auto key =
              std::make_tuple(idx.vertex_index, idx.texcoord_index, idx.normal_index, owner);
          auto [it, inserted] =
              vertexOf.emplace(key, static_cast<std::uint32_t>(scene.positions.size()));
          const std::size_t v = static_cast<std::size_t>(idx.vertex_index);
          const glm::vec3 position(attrib.vertices[3 * v], attrib.vertices[3 * v + 1],
                                   attrib.vertices[3 * v + 2]);
          if (inserted) {
            scene.positions.push_back(position);
            glm::vec3 normal(0.0f);
            if (idx.normal_index >= 0) {
              const std::size_t ni = static_cast<std::size_t>(idx.normal_index);
              const glm::vec3 raw(attrib.normals[3 * ni], attrib.normals[3 * ni + 1],
                                  attrib.normals[3 * ni + 2]);
              const float len = glm::length(raw);
              if (std::isfinite(len) && len > 0)
                normal = raw / len;
              else
                ++scene.stats.repairedNormals;
            }
            scene.normals.push_back(normal);
            glm::vec2 uv(0.0f);
            if (idx.texcoord_index >= 0) {
              const std::size_t ti = static_cast<std::size_t>(idx.texcoord_index);
              // OBJ's v runs up, glTF's down.
              uv = glm::vec2(attrib.texcoords[2 * ti], 1.0f - attrib.texcoords[2 * ti + 1]);
              if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) {
                uv = glm::vec2(0.0f);
                ++scene.stats.repairedTexcoords;
              }
            }
            scene.texcoords0.push_back(uv);
            scene.sourceVertex.push_back(static_cast<std::uint32_t>(scene.positions.size() - 1) -
                                         inst.firstVertex);
          }
          corners.push_back(it->second);
          points.push_back(position);
        }
        for (const glm::uvec3& t : triangulate(points)) {
          scene.triangles.emplace_back(corners[t.x], corners[t.y], corners[t.z]);
          scene.triangleMaterial.push_back(material);
          scene.triangleInstance.push_back(instanceIndex);
          scene.triangleSurface.push_back(surface);
        }
        if (points.size() >= 3) ++surface;
      }
      inst.vertexCount = static_cast<std::uint32_t>(scene.positions.size()) - inst.firstVertex;
      inst.sourceVertexCount = inst.vertexCount;
      inst.triangleCount = static_cast<std::uint32_t>(scene.triangles.size()) - inst.firstTriangle;
      if (inst.triangleCount > 0) {
        scene.instances.push_back(inst);
        ++primitive;
      }
    }
  }
  assignSurfaces(scene, /*keepExisting=*/true);
  finishScene(scene);
  // After finishScene, so that the document carries the generated normals.
  scene.source = documentFromScene(scene, std::move(imageBytes), imageUris);
  return scene;
}

}  // namespace lightbake

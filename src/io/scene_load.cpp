#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/memory.h>

#include "core/file_util.h"
#include "geometry/degenerate.h"
#include "io/import_internal.h"

namespace lightbake {
namespace fs = std::filesystem;

namespace {

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool looksLikeJson(const std::vector<std::uint8_t>& bytes) {
  std::size_t i = 0;
  if (bytes.size() >= 3 && bytes[0] == 0xEF && bytes[1] == 0xBB && bytes[2] == 0xBF) i = 3;
  while (i < bytes.size() && std::isspace(bytes[i])) ++i;
  return i < bytes.size() && bytes[i] == '{';
}

Scene loadWithinBudget(const fs::path& path, const LoadOptions& options) {
  if (options.maxTextureSize < 1)
    throw OptionsError("LoadOptions::maxTextureSize",
                       fmt::format("LoadOptions::maxTextureSize must be at least 1, not {}",
                                   options.maxTextureSize));
  MemoryBudget budget(options.memoryLimit, "LoadOptions::memoryLimit");
  const std::string ext = lowerExtension(path);
  if (ext == ".obj") {
    Scene scene = importObj(path, options, budget);
    // OBJ has groups, not a hierarchy: --exclude names a group.
    for (const std::string& name : options.exclude) {
      bool found = false;
      for (PrimitiveInstance& inst : scene.instances)
        if (inst.name == name) {
          inst.castShadows = inst.receiveLightmap = inst.contributeGI = false;
          inst.excluded = found = true;
        }
      if (!found)
        throw Error(fmt::format("{}: --exclude {}: no group of the scene is called that",
                                path.string(), name));
    }
    return scene;
  }
  Scene scene;
  {  // the file's bytes are freed before finishScene
    std::error_code ec;
    const std::uintmax_t size = fs::file_size(path, ec);
    if (!ec) budget.charge(size, path.string() + ": reading the file");
    const std::vector<std::uint8_t> bytes = readFileBytes(path);
    if (!looksLikeGlb(bytes) && !looksLikeJson(bytes)) {
      if (ext == ".gltf")
        throw Error(fmt::format("{}: bad JSON: a .gltf file must start with '{{'", path.string()));
      if (ext == ".glb")
        throw Error(
            fmt::format("{}: not a .glb file: no \"glTF\" magic at the start", path.string()));
      throw Error(fmt::format("{}: not a glTF (.gltf, .glb) or OBJ file", path.string()));
    }
    scene = importGltf(path, bytes, options, budget);
    assignSurfaces(scene, /*keepExisting=*/false);
  }
  finishScene(scene);
  return scene;
}

}  // namespace

// The parsers' own allocations are sized from the file too: a count the budget let through but
// that still cannot be had is a problem of the file (or the machine), not a bug.
Scene loadScene(const fs::path& path, const LoadOptions& options) {
  try {
    return loadWithinBudget(path, options);
  } catch (const std::bad_alloc&) {
    throw Error(
        fmt::format("{}: out of memory while reading it (the memory limit is {}; lower "
                    "LoadOptions::memoryLimit to be refused sooner)",
                    path.string(), formatBytes(effectiveMemoryLimit(options.memoryLimit))));
  } catch (const std::length_error& e) {
    throw Error(fmt::format("{}: declares a size too large to hold ({})", path.string(), e.what()));
  }
}

void finishScene(Scene& scene) {
  const std::size_t n = scene.triangles.size();
  // Importers may already have flagged triangles that are degenerate in the file's own
  // coordinates (a transform's rounding can make an exactly flat triangle look slightly open).
  scene.triangleDegenerate.resize(n, 0);
  scene.stats.sourceTriangles = static_cast<std::uint32_t>(n);
  std::uint32_t degenerate = 0, zeroArea = 0;
  for (std::size_t t = 0; t < n; ++t) {
    const glm::uvec3 v = scene.triangles[t];
    const glm::dvec3 a(scene.positions[v.x]), b(scene.positions[v.y]), c(scene.positions[v.z]);
    const double twiceArea = glm::length(glm::cross(b - a, c - a));
    if (twiceArea == 0.0) scene.triangleDegenerate[t] = 1;
    zeroArea += scene.triangleDegenerate[t];
    // Collinear up to float rounding is degenerate too (geometry/degenerate.h).
    if (!scene.triangleDegenerate[t] && collinearUpToRounding(a, b, c, twiceArea))
      scene.triangleDegenerate[t] = 1;
    degenerate += scene.triangleDegenerate[t];
  }
  scene.stats.zeroAreaTriangles = zeroArea;
  scene.stats.degenerateTriangles = degenerate;

  // Shading normals that were missing or unusable (the importers leave them zero, counting the
  // unusable ones in stats.repairedNormals) become the face normal of a triangle using
  // the vertex (area-weighted over all of them).
  std::vector<glm::dvec3> faceSum(scene.positions.size(), glm::dvec3(0.0));
  std::vector<bool> needs(scene.positions.size(), false);
  bool any = false;
  for (std::size_t i = 0; i < scene.normals.size(); ++i)
    if (scene.normals[i] == glm::vec3(0.0f)) needs[i] = any = true;
  if (any) {
    for (std::size_t t = 0; t < n; ++t) {
      if (scene.triangleDegenerate[t]) continue;
      const glm::uvec3 v = scene.triangles[t];
      const glm::dvec3 a(scene.positions[v.x]), b(scene.positions[v.y]), c(scene.positions[v.z]);
      const glm::dvec3 face = glm::cross(b - a, c - a);
      for (int k = 0; k < 3; ++k)
        if (needs[v[k]]) faceSum[v[k]] += face;
    }
    for (std::size_t i = 0; i < needs.size(); ++i) {
      if (!needs[i]) continue;
      const double len = glm::length(faceSum[i]);
      scene.normals[i] = len > 0 ? glm::vec3(faceSum[i] / len) : glm::vec3(0, 0, 1);
    }
  }

  if (n == 0)
    throw Error(fmt::format(
        "{}: no triangles to light{}{}", scene.sourcePath,
        scene.stats.ignoredPrimitives ? " (only points or lines)" : "",
        scene.warnings.empty() ? "" : fmt::format(" (warning: {})", scene.warnings.front())));
  if (degenerate == n)
    throw Error(
        fmt::format("{}: no triangles to light: all {} triangles are degenerate (zero area)",
                    scene.sourcePath, n));
}

void Scene::bounds(glm::vec3& lo, glm::vec3& hi) const {
  lo = glm::vec3(std::numeric_limits<float>::max());
  hi = glm::vec3(-std::numeric_limits<float>::max());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    if (!triangleDegenerate.empty() && triangleDegenerate[t]) continue;
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, positions[triangles[t][k]]);
      hi = glm::max(hi, positions[triangles[t][k]]);
    }
  }
}

}  // namespace lightbake

// Surface (polygon) IDs: the unit later stages treat as one face. In glTF a polygon has been
// triangulated away, so it is recovered as a maximal set of edge-connected coplanar triangles
// of one primitive and material.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

#include "core/disjoint_sets.h"
#include "geometry/scene_triangle.h"
#include "io/import_internal.h"

namespace lightbake {

namespace {

std::uint64_t positionKey(const glm::vec3& p) {
  // Exact positions: triangles of one polygon share their corner positions bit for bit, even
  // when the file splits vertices for other attributes. (+0 and -0 compare equal.)
  std::uint32_t b[3];
  for (int i = 0; i < 3; ++i) {
    const float v = p[i] == 0.0f ? 0.0f : p[i];
    std::memcpy(&b[i], &v, 4);
  }
  // FNV-1a, a word at a time: only the speed of the weld depends on it.
  constexpr std::uint64_t kFnvOffset = 1469598103934665603ull, kFnvPrime = 1099511628211ull;
  std::uint64_t h = kFnvOffset;
  for (std::uint32_t x : b) h = (h ^ x) * kFnvPrime;
  return h;
}

}  // namespace

void assignSurfaces(Scene& scene, bool keepExisting) {
  const std::size_t n = scene.triangles.size();
  if (keepExisting && scene.triangleSurface.size() == n) {
    std::uint32_t count = 0;
    for (std::uint32_t s : scene.triangleSurface) count = std::max(count, s + 1);
    scene.surfaceCount = count;
    return;
  }
  // Triangles of one polygon are coplanar up to the rounding of their corners: normals within
  // about 0.26 degrees.
  constexpr double kCoplanarCos = 0.99999;

  DisjointSets sets(n);
  for (const PrimitiveInstance& inst : scene.instances) {
    // Weld by position, then collect each undirected edge's triangles.
    std::unordered_map<std::uint64_t, std::uint32_t> weld;
    std::vector<std::uint32_t> welded(inst.vertexCount);
    std::vector<glm::vec3> firstPosition;
    for (std::uint32_t v = 0; v < inst.vertexCount; ++v) {
      const glm::vec3& p = scene.positions[inst.firstVertex + v];
      auto [it, inserted] =
          weld.emplace(positionKey(p), static_cast<std::uint32_t>(firstPosition.size()));
      if (inserted) firstPosition.push_back(p);
      // A hash collision between different positions would merge them; check and keep apart.
      welded[v] = firstPosition[it->second] == p ? it->second : static_cast<std::uint32_t>(-1);
      if (welded[v] == static_cast<std::uint32_t>(-1)) {
        welded[v] = static_cast<std::uint32_t>(firstPosition.size());
        firstPosition.push_back(p);
      }
    }
    std::unordered_map<std::uint64_t, std::uint32_t> edgeOwner;
    for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
      const glm::uvec3 tri = scene.triangles[t];
      const glm::dvec3 nt = triangleNormal(scene, t);
      if (nt == glm::dvec3(0.0)) continue;
      for (int e = 0; e < 3; ++e) {
        std::uint32_t w0 = welded[tri[e] - inst.firstVertex];
        std::uint32_t w1 = welded[tri[(e + 1) % 3] - inst.firstVertex];
        if (w0 == w1) continue;
        if (w0 > w1) std::swap(w0, w1);
        const std::uint64_t key = (static_cast<std::uint64_t>(w0) << 32) | w1;
        auto [it, inserted] = edgeOwner.emplace(key, t);
        if (inserted) continue;
        const std::uint32_t u = it->second;
        if (scene.triangleMaterial[u] != scene.triangleMaterial[t]) continue;
        const glm::dvec3 nu = triangleNormal(scene, u);
        // Same facing plane: normals agree (so no fold back either).
        if (nu != glm::dvec3(0.0) && glm::dot(nt, nu) >= kCoplanarCos) sets.unite(u, t);
      }
    }
  }
  // Dense IDs in order of first triangle.
  scene.triangleSurface = sets.denseLabels(&scene.surfaceCount);
}

}  // namespace lightbake

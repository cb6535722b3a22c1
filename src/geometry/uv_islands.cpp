#include "geometry/uv_islands.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <unordered_map>

#include "core/check.h"
#include "core/disjoint_sets.h"

namespace lightbake {

namespace {

// Five floats per corner: position x, y, z and UV u, v.
constexpr std::size_t kCornerFloats = 5;

// The instance and the values of one corner (or of an edge's two corners, in a canonical order).
template <std::size_t Floats>
struct LinkKey {
  std::uint32_t instance;
  std::array<float, Floats> values;
  bool operator==(const LinkKey& o) const {
    return instance == o.instance &&
           std::memcmp(values.data(), o.values.data(), sizeof values) == 0;
  }
};

// FNV-1a a word at a time, folded; only the speed of the lookups depends on it.
template <std::size_t Floats>
struct LinkKeyHash {
  std::size_t operator()(const LinkKey<Floats>& k) const {
    constexpr std::uint64_t kFnvOffset = 1469598103934665603ull, kFnvPrime = 1099511628211ull;
    std::uint64_t h = (kFnvOffset ^ k.instance) * kFnvPrime;
    for (float f : k.values) {
      std::uint32_t word;
      std::memcpy(&word, &f, sizeof word);
      h = (h ^ word) * kFnvPrime;
    }
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

std::array<float, kCornerFloats> cornerValues(const Scene& scene, const std::vector<glm::vec2>& uvs,
                                              std::uint32_t v) {
  const glm::vec3& p = scene.positions[v];
  return {p.x, p.y, p.z, uvs[v].x, uvs[v].y};
}

// -0 becomes +0, so that the two compare equal bit for bit.
template <std::size_t Floats>
void unsignZeros(std::array<float, Floats>& values) {
  for (float& f : values) f += 0.0f;
}

// Joins every triangle with the first one seen before it at the same key.
template <std::size_t Floats, typename KeysOf>
void joinAtEqualKeys(const Scene& scene, KeysOf keysOf, DisjointSets& sets) {
  std::unordered_map<LinkKey<Floats>, std::uint32_t, LinkKeyHash<Floats>> firstTriangleAt;
  firstTriangleAt.reserve(3 * scene.triangleCount());
  for (std::uint32_t t = 0; t < scene.triangleCount(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    for (int k = 0; k < 3; ++k) {
      const auto [it, inserted] = firstTriangleAt.emplace(keysOf(t, k), t);
      if (!inserted) sets.unite(t, it->second);
    }
  }
}

}  // namespace

std::vector<std::uint32_t> uvIslands(const Scene& scene, const std::vector<glm::vec2>& uvs,
                                     IslandLink link, std::uint32_t* count) {
  const std::size_t n = scene.triangleCount();
  LB_CHECK(uvs.size() == scene.vertexCount())
      << uvs.size() << " UVs for " << scene.vertexCount() << " vertices";
  LB_CHECK(scene.triangleInstance.size() == n && scene.triangleDegenerate.size() == n)
      << "the scene's per-triangle arrays do not match its " << n << " triangles";
  DisjointSets sets(n);
  if (link == IslandLink::Corner) {
    joinAtEqualKeys<kCornerFloats>(
        scene,
        [&](std::uint32_t t, int k) {
          LinkKey<kCornerFloats> key{scene.triangleInstance[t],
                                     cornerValues(scene, uvs, scene.triangles[t][k])};
          unsignZeros(key.values);
          return key;
        },
        sets);
  } else {
    joinAtEqualKeys<2 * kCornerFloats>(
        scene,
        [&](std::uint32_t t, int k) {
          const auto a = cornerValues(scene, uvs, scene.triangles[t][k]);
          const auto b = cornerValues(scene, uvs, scene.triangles[t][(k + 1) % 3]);
          // Either way round: the lexicographically smaller corner first.
          const bool swap = std::lexicographical_compare(b.begin(), b.end(), a.begin(), a.end());
          LinkKey<2 * kCornerFloats> key{scene.triangleInstance[t], {}};
          std::copy((swap ? b : a).begin(), (swap ? b : a).end(), key.values.begin());
          std::copy((swap ? a : b).begin(), (swap ? a : b).end(),
                    key.values.begin() + kCornerFloats);
          unsignZeros(key.values);
          return key;
        },
        sets);
  }
  return sets.denseLabels(count);
}

}  // namespace lightbake

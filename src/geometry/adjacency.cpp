#include "geometry/adjacency.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

namespace lightbake {

namespace {

// Vertices weld within this fraction of their instance's bounding-box diagonal: far below any
// modelled detail, far above float rounding of positions. At least kMinWeldMetres, for an
// instance of one point.
constexpr double kWeldFraction = 1e-6;
constexpr double kMinWeldMetres = 1e-9;
// Fibonacci hashing (2^64 / golden ratio): spreads cell keys over the table's slots.
constexpr std::uint64_t kFibonacciHash = 0x9E3779B97F4A7C15ull;

using Cell64 = glm::vec<3, std::int64_t>;  // grid cell coordinates

std::uint64_t cellKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  // 21 bits per axis is plenty: cells are kWeldFraction of the instance's size, so an instance
  // spans at most a million cells a side.
  auto f = [](std::int64_t v) { return static_cast<std::uint64_t>(v & 0x1FFFFF); };
  return f(x) | (f(y) << 21) | (f(z) << 42);
}

// Welds the vertices of one instance (see buildAdjacency): weldedVertex[v] for each of them.
void weldInstance(const Scene& scene, const PrimitiveInstance& inst,
                  std::vector<std::uint32_t>& weldedVertex) {
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v) {
    lo = glm::min(lo, scene.positions[v]);
    hi = glm::max(hi, scene.positions[v]);
  }
  const double tolerance =
      std::max(kWeldFraction * glm::length(glm::dvec3(hi - lo)), kMinWeldMetres);
  // Weld: a vertex joins the first earlier vertex within the tolerance in its own or a
  // neighbouring grid cell (cells as large as the tolerance), scanning the 27 cells in a fixed
  // order (z, then y, then x, each from -1 to +1) and each cell's vertices in the order they
  // came, so the result does not depend on where cell borders fall. Only vertices that joined
  // none (representatives) are candidates; they lie more than the tolerance apart, so a vertex
  // rarely has two within reach. They are found through a coarser grid (cells twice the
  // tolerance, so that the tolerance's ball touches at most 2 a side, not 3), a hash table of
  // the cells that hold one (open addressing, at least twice as many slots as vertices), each
  // with the list of its vertices in the order they came, linked through `after`; of those
  // within the tolerance, the one the 27-cell scan meets first wins.
  constexpr std::uint64_t kFree = ~std::uint64_t(0);  // cell keys use 63 bits
  constexpr std::uint32_t kNone = ~std::uint32_t(0);
  // Reach beyond the tolerance's ball in coarse cells: far above the rounding of positions.
  constexpr double kReachMargin = 1e-6;
  struct Cell {
    std::uint64_t key;
    std::uint32_t first, last;
  };
  int bits = 1;
  while ((std::size_t(1) << bits) < 2 * static_cast<std::size_t>(inst.vertexCount)) ++bits;
  std::vector<Cell> cells(std::size_t(1) << bits, Cell{kFree, kNone, kNone});
  std::vector<std::uint32_t> after(inst.vertexCount, kNone);
  auto slotOf = [&](std::uint64_t key) {
    std::size_t slot = static_cast<std::size_t>((key * kFibonacciHash) >> (64 - bits));
    while (cells[slot].key != key && cells[slot].key != kFree)
      slot = (slot + 1) & (cells.size() - 1);
    return slot;
  };
  // The fine cell of a vertex (as large as the tolerance): the scan order's reference.
  auto fineCell = [&](std::uint32_t v) {
    const glm::dvec3 p = (glm::dvec3(scene.positions[v]) - glm::dvec3(lo)) / tolerance;
    return Cell64(static_cast<std::int64_t>(std::floor(p.x)),
                  static_cast<std::int64_t>(std::floor(p.y)),
                  static_cast<std::int64_t>(std::floor(p.z)));
  };
  const double coarse = 2.0 * tolerance;
  for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v) {
    const glm::dvec3 q = (glm::dvec3(scene.positions[v]) - glm::dvec3(lo)) / coarse;
    const auto cell = [](double x) { return static_cast<std::int64_t>(std::floor(x)); };
    const Cell64 from(cell(q.x - 0.5 - kReachMargin), cell(q.y - 0.5 - kReachMargin),
                      cell(q.z - 0.5 - kReachMargin));
    const Cell64 to(cell(q.x + 0.5 + kReachMargin), cell(q.y + 0.5 + kReachMargin),
                    cell(q.z + 0.5 + kReachMargin));
    std::uint32_t found = v;
    int foundRank = 0;  // where the 27-cell scan meets `found`: its cell's offset, 0 to 26
    Cell64 own(0);
    bool ownKnown = false;
    for (std::int64_t z = from.z; z <= to.z; ++z)
      for (std::int64_t y = from.y; y <= to.y; ++y)
        for (std::int64_t x = from.x; x <= to.x; ++x) {
          const Cell& c = cells[slotOf(cellKey(x, y, z))];
          for (std::uint32_t w = c.first; w != kNone; w = after[w - inst.firstVertex]) {
            if (glm::length(glm::dvec3(scene.positions[w]) - glm::dvec3(scene.positions[v])) >
                tolerance)
              continue;
            if (!ownKnown) {
              own = fineCell(v);
              ownKnown = true;
            }
            const Cell64 d = fineCell(w) - own;
            if (glm::any(glm::greaterThan(glm::abs(d), Cell64(1)))) continue;  // unscanned
            const int rank = static_cast<int>((d.z + 1) * 9 + (d.y + 1) * 3 + (d.x + 1));
            // The scan meets cells in rank order, and in a cell the earlier vertex first.
            if (found == v || rank < foundRank || (rank == foundRank && w < found)) {
              found = w;
              foundRank = rank;
            }
          }
        }
    weldedVertex[v] = found;
    if (found != v) continue;
    const std::uint64_t key = cellKey(cell(q.x), cell(q.y), cell(q.z));
    Cell& c = cells[slotOf(key)];
    if (c.key == kFree) {
      c = Cell{key, v, v};
    } else {
      after[c.last - inst.firstVertex] = v;
      c.last = v;
    }
  }
}

// Links the triangles of one instance across their edges (see buildAdjacency), by the welded
// vertices.
void linkInstanceEdges(const Scene& scene, const PrimitiveInstance& inst, Adjacency& adj) {
  // Edges: key (smaller, larger welded vertex). A manifold edge has exactly two triangles,
  // which become neighbours. Where more meet (coincident duplicate faces, fins), the two
  // halves of one polygon (same surface ID) still pair up; everything else stays apart.
  struct EdgeUse {
    std::uint64_t key;
    std::uint32_t triangle;
    int edge;
  };
  std::vector<EdgeUse> uses;
  uses.reserve(static_cast<std::size_t>(inst.triangleCount) * 3);
  for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const std::uint8_t contact =
        scene.triangleContactEdges.empty() ? 0 : scene.triangleContactEdges[t];
    for (int e = 0; e < 3; ++e) {
      // Where geometry stands on the surface, neither side is the other's neighbour.
      if (contact & (1u << e)) continue;
      std::uint32_t a = adj.weldedVertex[scene.triangles[t][e]];
      std::uint32_t b = adj.weldedVertex[scene.triangles[t][(e + 1) % 3]];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      uses.push_back({(static_cast<std::uint64_t>(a) << 32) | b, t, e});
    }
  }
  // In parallel, by a total order (a triangle's two uses of one edge, where it folds onto
  // itself, go by their edge numbers): no two orders of equal uses can differ.
  tbb::parallel_sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    return x.key < y.key || (x.key == y.key && (x.triangle < y.triangle ||
                                                (x.triangle == y.triangle && x.edge < y.edge)));
  });
  auto link = [&](const EdgeUse& x, const EdgeUse& y) {
    adj.neighbour[x.triangle][x.edge] = static_cast<std::int32_t>(y.triangle);
    adj.neighbour[y.triangle][y.edge] = static_cast<std::int32_t>(x.triangle);
  };
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t end = i + 1;
    while (end < uses.size() && uses[end].key == uses[i].key) ++end;
    if (end - i == 2 && uses[i].triangle != uses[i + 1].triangle) {
      link(uses[i], uses[i + 1]);
    } else if (end - i > 2) {
      for (std::size_t j = i; j < end; ++j) {
        // Pair a use with the one other use of its surface, if there is exactly one.
        std::size_t mate = end;
        int sameSurface = 0;
        for (std::size_t k = i; k < end; ++k)
          if (k != j &&
              scene.triangleSurface[uses[k].triangle] == scene.triangleSurface[uses[j].triangle]) {
            mate = k;
            ++sameSurface;
          }
        if (sameSurface == 1 && mate > j && uses[mate].triangle != uses[j].triangle)
          link(uses[j], uses[mate]);
      }
    }
    i = end;
  }
}

}  // namespace

Adjacency buildAdjacency(const Scene& scene) {
  Adjacency adj;
  const std::size_t n = scene.triangles.size();
  adj.neighbour.assign(n, {-1, -1, -1});
  adj.weldedVertex.resize(scene.positions.size());
  for (std::uint32_t v = 0; v < adj.weldedVertex.size(); ++v) adj.weldedVertex[v] = v;
  // Instances whose triangles use only their own vertices (as the loaders make them) are done
  // each on its own, at once; otherwise in order, each seeing what those before it welded.
  const bool ownVertices = std::all_of(
      scene.instances.begin(), scene.instances.end(), [&](const PrimitiveInstance& inst) {
        for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t)
          for (int k = 0; k < 3; ++k)
            if (scene.triangles[t][k] - inst.firstVertex >= inst.vertexCount) return false;
        return true;
      });
  auto one = [&](std::size_t i) {
    const PrimitiveInstance& inst = scene.instances[i];
    if (inst.vertexCount == 0) return;
    weldInstance(scene, inst, adj.weldedVertex);
    linkInstanceEdges(scene, inst, adj);
  };
  if (ownVertices)
    tbb::parallel_for(std::size_t(0), scene.instances.size(), one);
  else
    for (std::size_t i = 0; i < scene.instances.size(); ++i) one(i);
  return adj;
}

}  // namespace lightbake

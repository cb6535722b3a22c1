// Chart building. Both modes share the skeleton: group triangles of one object (the primitive
// instances of one node and mesh: a chart may span its primitives, whatever their materials)
// into charts by growing over edges, give each chart a UV function of (welded) position so that
// shared edges share UVs exactly, and split any chart whose UVs overlap themselves.
#include <lightbake/unwrap.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <deque>
#include <map>
#include <numeric>
#include <set>
#include <tuple>
#include <unordered_map>

#include <fmt/format.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <lightbake/error.h>

#include "core/check.h"
#include "core/math.h"
#include "geometry/adjacency.h"
#include "geometry/distortion.h"
#include "unwrap/chart_merge.h"
#include "unwrap/lscm.h"

namespace lightbake {

namespace {

// Radians per degree, as one factor: angle x kDegrees.
constexpr double kDegrees = kPi / 180.0;
// Rounds of joining neighbouring curved pieces (see mergePieces): within one grown region, and
// then across the regions of an object.
constexpr int kMergeRoundsInRegion = 8;
constexpr int kMergeRoundsAcrossRegions = 1;
// Tries of merges across regions run this many at once per thread (mergePieces): more keep the
// threads busy through tries of different cost, fewer waste less on tries an earlier merge of
// the batch made moot. (The outcome is the same at any batch size.)
constexpr std::size_t kMergeBatchPerThread = 4;
// Vertices of different primitives of one object weld within this fraction of the object's
// bounding-box diagonal (as buildAdjacency welds those of one primitive).
constexpr double kObjectWeldFraction = 1e-6;
constexpr double kMinObjectWeldMetres = 1e-9;

// The objects of a scene: its instances grouped by (node, mesh, texelScale, back side), in the
// order of their first instance. Charts may span the primitives of one object: light does not
// care which material a wall has, and the export writes TEXCOORD_1 per triangle corner. The
// back sides that splitDoubleSided made are an object of their own: a chart never wraps from
// one side of a surface round its border onto the other.
std::vector<std::vector<std::uint32_t>> objectsOf(const Scene& scene) {
  std::map<std::tuple<int, int, float, bool>, std::size_t> index;
  std::vector<std::vector<std::uint32_t>> objects;
  for (std::uint32_t i = 0; i < scene.instances.size(); ++i) {
    const PrimitiveInstance& inst = scene.instances[i];
    if (inst.node < 0) {
      objects.push_back({i});
      continue;
    }
    auto [it, fresh] = index.emplace(
        std::make_tuple(inst.node, inst.mesh, inst.texelScale, inst.backOf >= 0), objects.size());
    if (fresh) objects.emplace_back();
    objects[it->second].push_back(i);
  }
  return objects;
}

// Joins the primitives of each object of several (objectsOf) in `adjacency`: vertices at the
// same position (within the tolerance, by grid cell: two that a cell border separates stay
// apart, a seam as before) share one welded ID, and border edges that exactly two triangles of
// different primitives use become neighbours.
void linkObjects(const Scene& scene, const std::vector<std::vector<std::uint32_t>>& objects,
                 Adjacency& adjacency) {
  for (const std::vector<std::uint32_t>& object : objects) {
    if (object.size() < 2) continue;
    glm::dvec3 lo(INFINITY), hi(-INFINITY);
    for (std::uint32_t i : object) {
      const PrimitiveInstance& inst = scene.instances[i];
      for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v) {
        lo = glm::min(lo, glm::dvec3(scene.positions[v]));
        hi = glm::max(hi, glm::dvec3(scene.positions[v]));
      }
    }
    if (!(lo.x <= hi.x)) continue;
    const double tolerance =
        std::max(kObjectWeldFraction * glm::length(hi - lo), kMinObjectWeldMetres);
    std::map<std::tuple<std::int64_t, std::int64_t, std::int64_t>, std::uint32_t> cellRep;
    for (std::uint32_t i : object) {
      const PrimitiveInstance& inst = scene.instances[i];
      for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v) {
        const std::uint32_t own = adjacency.weldedVertex[v];
        const glm::dvec3 c = glm::floor((glm::dvec3(scene.positions[own]) - lo) / tolerance);
        const auto key =
            std::make_tuple(static_cast<std::int64_t>(c.x), static_cast<std::int64_t>(c.y),
                            static_cast<std::int64_t>(c.z));
        adjacency.weldedVertex[v] = cellRep.emplace(key, own).first->second;
      }
    }
    struct EdgeUse {
      std::uint64_t key;
      std::uint32_t triangle;
      int edge;
    };
    std::vector<EdgeUse> uses;
    for (std::uint32_t i : object) {
      const PrimitiveInstance& inst = scene.instances[i];
      for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t)
        for (int e = 0; e < 3; ++e) {
          if (scene.triangleDegenerate[t] || adjacency.neighbour[t][e] >= 0) continue;
          // Where geometry stands on the surface (cutAtContacts), no chart crosses.
          if (!scene.triangleContactEdges.empty() && (scene.triangleContactEdges[t] >> e & 1))
            continue;
          std::uint32_t a = adjacency.weldedVertex[scene.triangles[t][e]];
          std::uint32_t b = adjacency.weldedVertex[scene.triangles[t][(e + 1) % 3]];
          if (a == b) continue;
          if (a > b) std::swap(a, b);
          uses.push_back({(static_cast<std::uint64_t>(a) << 32) | b, t, e});
        }
    }
    std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
      return x.key < y.key || (x.key == y.key && x.triangle < y.triangle);
    });
    for (std::size_t k = 0; k < uses.size();) {
      std::size_t end = k + 1;
      while (end < uses.size() && uses[end].key == uses[k].key) ++end;
      const EdgeUse &x = uses[k], &y = uses[end - 1];
      if (end - k == 2 &&
          scene.triangleInstance[x.triangle] != scene.triangleInstance[y.triangle]) {
        adjacency.neighbour[x.triangle][x.edge] = static_cast<std::int32_t>(y.triangle);
        adjacency.neighbour[y.triangle][y.edge] = static_cast<std::int32_t>(x.triangle);
      }
      k = end;
    }
  }
}

struct TriangleInfo {
  glm::dvec3 normal{0.0};  // unit geometric normal
  double area = 0.0;
};

// ---------------------------------------------------------------------------------------------
// Self-overlap in UV: a uniform grid over the chart's UV bounds; two triangles overlap when no
// edge normal of either separates their interiors (shared edges and corners do not count).
// What a test needs of each triangle alone (its bounds, edge normals and its own extent along
// them) is computed once, by the same operations the pairwise test would repeat.
class OverlapGrid {
 public:
  OverlapGrid(const std::vector<glm::dvec2>& uvs, std::size_t triangleCount) : uvs_(uvs) {
    lo_ = hi_ = uvs.empty() ? glm::dvec2(0.0) : uvs[0];
    for (const glm::dvec2& p : uvs) {
      lo_ = glm::min(lo_, p);
      hi_ = glm::max(hi_, p);
    }
    const glm::dvec2 extent = glm::max(hi_ - lo_, glm::dvec2(1e-12));
    // A few triangles (most charts) test each other in one cell: cheaper than filling a grid.
    constexpr std::size_t kOneCell = 16;
    const double cellsWanted = triangleCount <= kOneCell ? 1.0 : 2.0 * triangleCount;
    const double cell = std::sqrt(extent.x * extent.y / cellsWanted);
    cellSize_ = std::max(cell, std::max(extent.x, extent.y) / 4096.0);
    nx_ = std::max(1, std::min(4096, static_cast<int>(std::ceil(extent.x / cellSize_))));
    ny_ = std::max(1, std::min(4096, static_cast<int>(std::ceil(extent.y / cellSize_))));
    head_.assign(static_cast<std::size_t>(nx_) * ny_, -1);
    shapes_.resize(triangleCount);
    for (std::size_t t = 0; t < triangleCount; ++t) shapes_[t] = shapeOf(&uvs_[3 * t]);
  }

  // Does triangle `t` (UVs at 3t..3t+2) overlap any triangle inserted so far?
  bool overlapsInserted(std::uint32_t t) const {
    bool hit = false;
    forCells(t, [&](std::size_t cell) {
      for (std::int32_t e = head_[cell]; e >= 0; e = entries_[e].next)
        if (entries_[e].triangle != t && overlap(t, entries_[e].triangle)) {
          hit = true;
          return false;
        }
      return true;
    });
    return hit;
  }

  void insert(std::uint32_t t) {
    forCells(t, [&](std::size_t cell) {
      if (head_[cell] < 0) touched_.push_back(static_cast<std::uint32_t>(cell));
      entries_.push_back({t, head_[cell]});
      head_[cell] = static_cast<std::int32_t>(entries_.size() - 1);
      return true;
    });
  }

  // Empties the grid, as if just made.
  void clear() {
    for (std::uint32_t cell : touched_) head_[cell] = -1;
    touched_.clear();
    entries_.clear();
  }

 private:
  struct Shape {
    glm::dvec2 lo, hi;      // bounds
    glm::dvec2 axis[3];     // edge normals (unnormalized)
    double length[3];       // their lengths
    double min[3], max[3];  // the triangle's own extent along each
    double edge0;           // the length of its first edge
  };

  static Shape shapeOf(const glm::dvec2* p) {
    Shape s;
    s.lo = p[0];
    s.hi = s.lo;
    for (int k = 1; k < 3; ++k) {
      s.lo = glm::min(s.lo, p[k]);
      s.hi = glm::max(s.hi, p[k]);
    }
    for (int e = 0; e < 3; ++e) {
      const glm::dvec2 d = p[(e + 1) % 3] - p[e];
      s.axis[e] = glm::dvec2(-d.y, d.x);
      s.min[e] = INFINITY;
      s.max[e] = -INFINITY;
      for (int k = 0; k < 3; ++k) {
        const double v = glm::dot(s.axis[e], p[k]);
        s.min[e] = std::min(s.min[e], v);
        s.max[e] = std::max(s.max[e], v);
      }
      s.length[e] = glm::length(s.axis[e]);
    }
    s.edge0 = glm::length(p[1] - p[0]);
    return s;
  }

  template <typename F>
  void forCells(std::uint32_t t, F f) const {
    const glm::dvec2 lo = shapes_[t].lo, hi = shapes_[t].hi;
    const int x0 = std::clamp(static_cast<int>((lo.x - lo_.x) / cellSize_), 0, nx_ - 1);
    const int x1 = std::clamp(static_cast<int>((hi.x - lo_.x) / cellSize_), 0, nx_ - 1);
    const int y0 = std::clamp(static_cast<int>((lo.y - lo_.y) / cellSize_), 0, ny_ - 1);
    const int y1 = std::clamp(static_cast<int>((hi.y - lo_.y) / cellSize_), 0, ny_ - 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (!f(static_cast<std::size_t>(y) * nx_ + x)) return;
  }

  bool overlap(std::uint32_t a, std::uint32_t b) const {
    const Shape& sa = shapes_[a];
    const Shape& sb = shapes_[b];
    const double eps = 1e-6 * std::max(sa.edge0, sb.edge0);
    // Along each edge normal of one triangle: its own extent (cached), the other's projected;
    // a's extent first in each min and max, as the test has always taken them.
    auto separates = [eps](const Shape& own, const glm::dvec2* other, int e, bool ownIsA) {
      double lo = INFINITY, hi = -INFINITY;
      for (int k = 0; k < 3; ++k) {
        const double v = glm::dot(own.axis[e], other[k]);
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      if (own.length[e] == 0) return false;
      const double overlapping = ownIsA ? std::min(own.max[e], hi) - std::max(own.min[e], lo)
                                        : std::min(hi, own.max[e]) - std::max(lo, own.min[e]);
      return overlapping <= eps * own.length[e];
    };
    for (int e = 0; e < 3; ++e)
      if (separates(sa, &uvs_[3 * b], e, true)) return false;
    for (int e = 0; e < 3; ++e)
      if (separates(sb, &uvs_[3 * a], e, false)) return false;
    return true;
  }

  struct Entry {
    std::uint32_t triangle;
    std::int32_t next;  // the cell's next entry, or -1
  };

  const std::vector<glm::dvec2>& uvs_;
  glm::dvec2 lo_, hi_;
  double cellSize_ = 1.0;
  int nx_ = 1, ny_ = 1;
  std::vector<Shape> shapes_;
  std::vector<std::int32_t> head_;  // per cell: its latest entry, or -1
  std::vector<Entry> entries_;
  std::vector<std::uint32_t> touched_;  // cells with entries
};

// A chart under construction: Scene triangles and their corner UVs (texels, double).
struct ChartInProgress {
  std::vector<std::uint32_t> triangles;
  std::vector<glm::dvec2> uvs;  // 3 per triangle
  bool planar = true;
};

class Unwrapper {
 public:
  Unwrapper(const Scene& scene, const UnwrapOptions& options)
      : scene_(scene),
        options_(options),
        adjacency_(buildAdjacency(scene)),
        objects_(objectsOf(scene)) {
    linkObjects(scene, objects_, adjacency_);
    const std::size_t n = scene.triangles.size();
    info_.resize(n);
    for (std::size_t t = 0; t < n; ++t) {
      if (scene.triangleDegenerate[t]) continue;
      const glm::dvec3 a = position(t, 0), b = position(t, 1), c = position(t, 2);
      const glm::dvec3 cross = glm::cross(b - a, c - a);
      const double len = glm::length(cross);
      info_[t].area = 0.5 * len;
      info_[t].normal = len > 0 ? cross / len : glm::dvec3(0, 0, 1);
    }
    member_.assign(n, -1);
    assigned_.assign(n, 0);
    slot_.assign(n, 0);
    density_.assign(n, 1.0);
    // Hidden pieces (Scene::triangleHidden) get no chart: taken before any chart grows.
    for (std::size_t t = 0; t < std::min(n, scene.triangleHidden.size()); ++t)
      assigned_[t] = scene.triangleHidden[t];
  }

  Charts run() {
    Charts out;
    out.mode = options_.mode;
    out.texelsPerUnit = options_.texelsPerUnit;
    out.chartOfTriangle.assign(scene_.triangles.size(), -1);
    // Objects share no triangle and no edge: each one's drafts are made on its own, all at once,
    // and their charts come in the order of the objects.
    std::vector<std::vector<ChartInProgress>> draftsOf(objects_.size());
    for (const std::vector<std::uint32_t>& object : objects_) {
      const double density =
          static_cast<double>(options_.texelsPerUnit) * scene_.instances[object[0]].texelScale;
      for (std::uint32_t k : object) {
        const PrimitiveInstance& inst = scene_.instances[k];
        for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t)
          density_[t] = density;
      }
    }
    tbb::parallel_for(std::size_t(0), objects_.size(), [&](std::size_t o) {
      const std::vector<std::uint32_t>& object = objects_[o];
      if (!scene_.instances[object[0]].receiveLightmap) return;  // no charts: no light map
      std::vector<std::uint32_t> triangles;
      for (std::uint32_t k : object) {
        const PrimitiveInstance& inst = scene_.instances[k];
        for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t)
          triangles.push_back(t);
      }
      draftsOf[o] = options_.mode == UnwrapMode::Axis ? axisCharts(triangles)
                                                      : planarAndCurvedCharts(triangles);
    });
    for (std::size_t o = 0; o < objects_.size(); ++o) {
      const std::uint32_t i = objects_[o][0];
      for (ChartInProgress& d : draftsOf[o]) {
        Chart chart;
        chart.instance = scene_.triangleInstance[d.triangles[0]];
        chart.planar = d.planar;
        chart.triangles = std::move(d.triangles);
        // Chart-local: shift so the lower corner sits at a whole texel near the origin, which
        // keeps world-aligned texel grids intact in axis mode.
        glm::dvec2 lo(INFINITY);
        for (const glm::dvec2& p : d.uvs) lo = glm::min(lo, p);
        const glm::dvec2 shift = glm::floor(lo);
        chart.uvs.reserve(d.uvs.size());
        for (const glm::dvec2& p : d.uvs) {
          const glm::vec2 uv(p - shift);
          // A density times an instance's size near float's range: pack caps charts too large
          // for a page, with a warning, but its sub-texel grid (2^-24 of a page) would
          // overflow past 1e30 texels.
          if (!(std::abs(uv.x) < 1e30f) || !(std::abs(uv.y) < 1e30f))
            throw OptionsError(
                "UnwrapOptions::texelsPerUnit",
                fmt::format(
                    "texel density {:g} per unit (x {:g} for instance {}) makes a chart too large "
                    "for any light map: lower UnwrapOptions::texelsPerUnit",
                    options_.texelsPerUnit, scene_.instances[i].texelScale, i));
          chart.uvs.push_back(uv);
        }
        const auto index = static_cast<std::int32_t>(out.charts.size());
        for (std::uint32_t t : chart.triangles) out.chartOfTriangle[t] = index;
        out.charts.push_back(std::move(chart));
      }
    }
    mergeNeighbourCharts(scene_, adjacency_, options_, out);
    return out;
  }

 private:
  // The corner's own position: UVs are a continuous function of position, so corners welded
  // together land within rounding of each other, while a sliver whose short edge is below the
  // weld tolerance keeps its area.
  glm::dvec3 position(std::size_t t, int corner) const {
    return glm::dvec3(scene_.positions[scene_.triangles[t][corner]]);
  }

  // Connected triangles of the object reachable from `seed` through edges that `accept`s.
  template <typename Accept>
  std::vector<std::uint32_t> grow(std::uint32_t seed, Accept accept) {
    std::vector<std::uint32_t> group{seed};
    member_[seed] = 1;
    for (std::size_t head = 0; head < group.size(); ++head) {
      const std::uint32_t t = group[head];
      for (int e = 0; e < 3; ++e) {
        const std::int32_t u = adjacency_.neighbour[t][e];
        if (u < 0 || member_[u] >= 0 || assigned_[u]) continue;
        if (!accept(static_cast<std::uint32_t>(u))) continue;
        member_[u] = 1;
        group.push_back(static_cast<std::uint32_t>(u));
      }
    }
    for (std::uint32_t t : group) member_[t] = -1;
    return group;
  }

  template <typename Project>
  ChartInProgress project(const std::vector<std::uint32_t>& triangles, Project uvOf) const {
    ChartInProgress d;
    d.triangles = triangles;
    d.uvs.reserve(3 * triangles.size());
    for (std::uint32_t t : triangles)
      for (int k = 0; k < 3; ++k) d.uvs.push_back(uvOf(position(t, k)) * density_[t]);
    return d;
  }

  // Splits a draft into parts whose UVs do not overlap: greedy growth that refuses a triangle
  // overlapping the part grown so far.
  std::vector<ChartInProgress> splitOverlaps(ChartInProgress draft) {
    const std::size_t n = draft.triangles.size();
    if (n < 2) return {std::move(draft)};  // nothing to overlap
    OverlapGrid grid(draft.uvs, n);
    bool any = false;
    for (std::uint32_t i = 0; i < n && !any; ++i) {
      any = grid.overlapsInserted(i);
      grid.insert(i);
    }
    if (!any) return {std::move(draft)};
    std::unordered_map<std::uint32_t, std::uint32_t> local;
    for (std::uint32_t i = 0; i < n; ++i) local[draft.triangles[i]] = i;
    std::vector<std::int32_t> part(n, -1);
    std::vector<ChartInProgress> parts;
    for (std::uint32_t seed = 0; seed < n; ++seed) {
      if (part[seed] >= 0) continue;
      const auto id = static_cast<std::int32_t>(parts.size());
      grid.clear();
      std::deque<std::uint32_t> queue{seed};
      part[seed] = id;
      grid.insert(seed);
      ChartInProgress piece;
      piece.planar = draft.planar;
      while (!queue.empty()) {
        const std::uint32_t i = queue.front();
        queue.pop_front();
        piece.triangles.push_back(draft.triangles[i]);
        for (int k = 0; k < 3; ++k) piece.uvs.push_back(draft.uvs[3 * i + k]);
        for (int e = 0; e < 3; ++e) {
          const std::int32_t u = adjacency_.neighbour[draft.triangles[i]][e];
          if (u < 0) continue;
          auto it = local.find(static_cast<std::uint32_t>(u));
          if (it == local.end() || part[it->second] >= 0) continue;
          if (grid.overlapsInserted(it->second)) continue;
          part[it->second] = id;
          grid.insert(it->second);
          queue.push_back(it->second);
        }
      }
      parts.push_back(std::move(piece));
    }
    return parts;
  }

  // ---- axis mode ------------------------------------------------------------------------------
  static int axisKey(const glm::dvec3& n) {
    const glm::dvec3 a = glm::abs(n);
    const int axis = a.z >= a.x && a.z >= a.y ? 2 : (a.y >= a.x ? 1 : 0);
    return axis * 2 + (n[axis] < 0 ? 1 : 0);
  }

  static glm::dvec2 axisProject(int key, const glm::dvec3& p) {
    // Right-handed (u, v, n) so that front faces keep their winding; the sign flips u.
    const double s = key % 2 == 0 ? 1.0 : -1.0;
    switch (key / 2) {
      case 2:
        return glm::dvec2(s * p.x, p.y);  // XY
      case 1:
        return glm::dvec2(s * p.z, p.x);  // ZX
      default:
        return glm::dvec2(s * p.y, p.z);  // YZ
    }
  }

  std::vector<ChartInProgress> axisCharts(const std::vector<std::uint32_t>& triangles) {
    std::vector<ChartInProgress> drafts;
    std::vector<std::pair<int, std::vector<std::uint32_t>>> groups;
    for (std::uint32_t t : triangles) {
      if (scene_.triangleDegenerate[t] || assigned_[t]) continue;
      const int key = axisKey(info_[t].normal);
      std::vector<std::uint32_t> group =
          grow(t, [&](std::uint32_t u) { return axisKey(info_[u].normal) == key; });
      for (std::uint32_t g : group) assigned_[g] = 1;
      groups.emplace_back(key, std::move(group));
    }
    // Each group's charts on its own, in parallel, in the order of the groups.
    std::vector<std::vector<ChartInProgress>> made(groups.size());
    tbb::parallel_for(std::size_t(0), groups.size(), [&](std::size_t k) {
      const int key = groups[k].first;
      made[k] = splitOverlaps(
          project(groups[k].second, [key](const glm::dvec3& p) { return axisProject(key, p); }));
    });
    for (std::vector<ChartInProgress>& part : made)
      for (ChartInProgress& d : part) drafts.push_back(std::move(d));
    return drafts;
  }

  // ---- charts mode ----------------------------------------------------------------------------
  static glm::dvec2 planeProject(const glm::dvec3& normal, const glm::dvec3& p) {
    // Tangent from the world axis least aligned with the normal: deterministic, and for walls
    // and floors it lines the texel grid up with the world axes.
    const glm::dvec3 a = glm::abs(normal);
    const glm::dvec3 helper = a.x <= a.y && a.x <= a.z ? glm::dvec3(1, 0, 0)
                              : a.y <= a.z             ? glm::dvec3(0, 1, 0)
                                                       : glm::dvec3(0, 0, 1);
    const glm::dvec3 tangent = glm::normalize(glm::cross(helper, normal));
    const glm::dvec3 bitangent = glm::cross(normal, tangent);
    return glm::dvec2(glm::dot(p, tangent), glm::dot(p, bitangent));
  }

  glm::dvec3 bestFitNormal(const std::vector<std::uint32_t>& group) const {
    glm::dvec3 sum(0.0);
    for (std::uint32_t t : group) sum += info_[t].normal * info_[t].area;
    const double len = glm::length(sum);
    return len > 0 ? sum / len : info_[group[0]].normal;
  }

  // Per entry k of `triangles` (an object's): a dense slot for its surface, `slots` of them.
  // The loader numbers surfaces densely in triangle order, so the surfaces of an object span
  // about as many IDs as it has triangles: slots count from the lowest; a wider span is
  // numbered by rank.
  std::vector<std::uint32_t> surfaceSlots(const std::vector<std::uint32_t>& triangles,
                                          std::uint32_t& slots) const {
    const auto count = static_cast<std::uint32_t>(triangles.size());
    std::vector<std::uint32_t> slot(count);
    slots = 0;
    std::uint32_t lo = UINT32_MAX, hi = 0;
    for (std::uint32_t t : triangles) {
      lo = std::min(lo, scene_.triangleSurface[t]);
      hi = std::max(hi, scene_.triangleSurface[t]);
    }
    if (count > 0 && hi - lo <= 2 * count) {
      for (std::uint32_t k = 0; k < count; ++k) slot[k] = scene_.triangleSurface[triangles[k]] - lo;
      slots = hi - lo + 1;
    } else {
      std::vector<std::uint32_t> ids;
      for (std::uint32_t t : triangles) ids.push_back(scene_.triangleSurface[t]);
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      for (std::uint32_t k = 0; k < count; ++k)
        slot[k] = static_cast<std::uint32_t>(
            std::lower_bound(ids.begin(), ids.end(), scene_.triangleSurface[triangles[k]]) -
            ids.begin());
      slots = static_cast<std::uint32_t>(ids.size());
    }
    return slot;
  }

  std::vector<ChartInProgress> planarAndCurvedCharts(const std::vector<std::uint32_t>& triangles) {
    std::vector<ChartInProgress> drafts;
    const double planarCos = std::cos(options_.planarConeDegrees * kDegrees);
    const double curvedCos = std::cos(0.5 * options_.curvedConeDegrees * kDegrees);

    // Seeds: triangles of the largest surfaces first, so a big n-gon is never cut by a
    // neighbour's group.
    std::uint32_t slots = 0;
    const std::vector<std::uint32_t> slotOfEntry = surfaceSlots(triangles, slots);
    // slot_[t]: the surface slot of triangle t of this object.
    for (std::size_t k = 0; k < triangles.size(); ++k) slot_[triangles[k]] = slotOfEntry[k];
    const std::vector<std::uint32_t>& slot = slot_;
    std::vector<double> surfaceArea(slots, 0.0);
    std::vector<std::uint32_t> surfaceTriangles(slots, 0);
    std::vector<std::uint32_t> order;
    for (std::uint32_t t : triangles) {
      if (scene_.triangleDegenerate[t]) continue;
      surfaceArea[slot[t]] += info_[t].area;
      ++surfaceTriangles[slot[t]];
      order.push_back(t);
    }
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return surfaceArea[slot[a]] > surfaceArea[slot[b]];
    });

    // Planar groups. A group is kept when it is more than a facet (four triangles or more, one
    // of its polygons made of several: a wall, a floor), or when every edge around it is a
    // crease (a box's face, a step);
    // otherwise it is a facet of a curved region (a quad of a cylinder) and waits for the LSCM
    // pass, where it joins its neighbours in one chart instead of making a tiny chart alone.
    constexpr std::size_t kMoreThanAFacet = 4;
    std::vector<std::uint8_t> tried(scene_.triangles.size(), 0);
    std::vector<std::vector<std::uint32_t>> planar;
    for (std::uint32_t seed : order) {
      if (assigned_[seed] || tried[seed]) continue;
      const glm::dvec3 n0 = info_[seed].normal;
      std::vector<std::uint32_t> group =
          grow(seed, [&](std::uint32_t u) { return glm::dot(info_[u].normal, n0) >= planarCos; });
      bool polygon = false;
      for (std::uint32_t t : group) polygon |= surfaceTriangles[slot[t]] > 1;
      const bool large = polygon && group.size() >= kMoreThanAFacet;
      bool creased = true;
      if (!large) {
        for (std::uint32_t t : group) member_[t] = 1;
        for (std::uint32_t t : group)
          for (int e = 0; e < 3 && creased; ++e) {
            const std::int32_t u = adjacency_.neighbour[t][e];
            if (u >= 0 && member_[u] < 0 && glm::dot(info_[u].normal, n0) >= curvedCos)
              creased = false;
          }
        for (std::uint32_t t : group) member_[t] = -1;
      }
      if (!large && !creased) {
        for (std::uint32_t t : group) tried[t] = 1;
        continue;
      }
      for (std::uint32_t t : group) assigned_[t] = 1;
      planar.push_back(std::move(group));
    }

    // Curved regions: grow within a normal cone, parameterize by LSCM, split what fails.
    std::vector<std::vector<std::uint32_t>> curved;
    for (std::uint32_t seed : order) {
      if (assigned_[seed]) continue;
      const glm::dvec3 n0 = info_[seed].normal;
      std::vector<std::uint32_t> group =
          grow(seed, [&](std::uint32_t u) { return glm::dot(info_[u].normal, n0) >= curvedCos; });
      for (std::uint32_t t : group) assigned_[t] = 1;
      curved.push_back(std::move(group));
    }

    // Groups are made one after another (each takes what the ones before left), their charts
    // each on its own, in parallel; the charts come in the order of their groups.
    std::vector<std::vector<ChartInProgress>> made(planar.size() + curved.size());
    tbb::parallel_for(std::size_t(0), made.size(), [&](std::size_t k) {
      if (k < planar.size()) {
        const glm::dvec3 normal = bestFitNormal(planar[k]);
        made[k] = splitOverlaps(
            project(planar[k], [&](const glm::dvec3& p) { return planeProject(normal, p); }));
      } else {
        parameterizeCurved(std::move(curved[k - planar.size()]), made[k]);
      }
    });
    for (std::size_t k = 0; k < planar.size(); ++k)
      for (ChartInProgress& d : made[k]) drafts.push_back(std::move(d));
    // The curved charts of neighbouring regions may fit together too: one round over the
    // object (a second gained little more at twice the cost on zdm2).
    const std::size_t firstCurved = drafts.size();
    for (std::size_t k = planar.size(); k < made.size(); ++k)
      for (ChartInProgress& d : made[k]) drafts.push_back(std::move(d));
    std::set<std::vector<std::uint32_t>> failed;
    mergePieces(drafts, firstCurved, failed, kMergeRoundsAcrossRegions, true);
    return drafts;
  }

  void parameterizeCurved(std::vector<std::uint32_t> group, std::vector<ChartInProgress>& drafts) {
    const std::size_t start = drafts.size();
    std::set<std::vector<std::uint32_t>> failed;  // sorted triangles of groups LSCM refused
    std::vector<std::vector<std::uint32_t>> work{std::move(group)};
    while (!work.empty()) {
      std::vector<std::uint32_t> g = std::move(work.back());
      work.pop_back();
      if (g.size() == 1) {
        // A lone triangle: flat projection onto its own plane.
        const glm::dvec3 normal = bestFitNormal(g);
        for (ChartInProgress& d : splitOverlaps(
                 project(g, [&](const glm::dvec3& p) { return planeProject(normal, p); })))
          drafts.push_back(std::move(d));
        continue;
      }
      ChartInProgress d;
      if (lscmDraft(g, d) && acceptable(d)) {
        drafts.push_back(std::move(d));
        continue;
      }
      std::vector<std::uint32_t> key = g;
      std::sort(key.begin(), key.end());
      failed.insert(std::move(key));
      auto [a, b] = bisect(g);
      work.push_back(std::move(b));
      work.push_back(std::move(a));
    }
    mergePieces(drafts, start, failed, kMergeRoundsInRegion, false);
  }

  // Neighbouring pieces of one curved region whose union still passes (its LSCM acceptable)
  // become one chart: bisection cuts a region in halves where the whole failed, and pieces on
  // either side of the cuts of different levels may fit together. Pairs go by the edges they
  // share (most first; ties: the lower pieces), each piece in one merge a round, rounds until
  // one merges nothing (`rounds` at most); unions known to fail are not tried again. Charts of
  // different regions (drafts from `start` on) are joined the same way.
  // Long: one round is the pairs by shared edges, then their tries in batches.
  void mergePieces(std::vector<ChartInProgress>& drafts, std::size_t start,
                   std::set<std::vector<std::uint32_t>>& failed, int rounds, bool speculate) {
    // Only pairs one of which is this small: two large pieces rarely fit together (each grew
    // as far as it could), and the LSCM of their union costs the most.
    constexpr std::size_t kMergeSmallest = 64;
    for (int round = 0; round < rounds && drafts.size() - start >= 2; ++round) {
      const std::size_t n = drafts.size() - start;
      const std::vector<std::tuple<int, std::uint32_t, std::uint32_t>> pairs =
          sharedEdgePairs(drafts, start);
      std::vector<std::uint8_t> used(n, 0), gone(n, 0);
      bool merged = false;
      // The pairs are tried in order, each as if alone: a try's outcome depends only on its two
      // pieces, which no earlier merge of the round changed (each piece merges once a round).
      // So the tries of a batch may run at once, their outcomes applied in order; one whose
      // piece an earlier pair of the batch took is dropped, as the plain loop would skip it.
      struct Try {
        std::uint32_t a, b;
        std::vector<std::uint32_t> triangles;  // a's, then b's
        std::vector<std::uint32_t> key;        // the same, sorted
        ChartInProgress draft;
        bool ok = false;
      };
      // One at a time on one thread: nothing to gain from trying ahead.
      const auto threads = static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
      const std::size_t batchSize = speculate && threads > 1 ? kMergeBatchPerThread * threads : 1;
      std::vector<Try> batch;
      for (std::size_t next = 0; next < pairs.size();) {
        batch.clear();
        for (; next < pairs.size() && batch.size() < batchSize; ++next) {
          const auto [count, a, b] = pairs[next];
          if (used[a] || used[b]) continue;
          if (std::min(drafts[start + a].triangles.size(), drafts[start + b].triangles.size()) >
              kMergeSmallest)
            continue;
          const std::vector<std::uint32_t>&ta = drafts[start + a].triangles,
                &tb = drafts[start + b].triangles;
          Try attempt{a, b, {}, {}, {}, false};
          attempt.triangles.reserve(ta.size() + tb.size());
          attempt.triangles.insert(attempt.triangles.end(), ta.begin(), ta.end());
          attempt.triangles.insert(attempt.triangles.end(), tb.begin(), tb.end());
          attempt.key = attempt.triangles;
          std::sort(attempt.key.begin(), attempt.key.end());
          if (failed.count(attempt.key)) continue;
          batch.push_back(std::move(attempt));
        }
        auto evaluate = [&](Try& attempt) {
          attempt.ok = lscmDraft(attempt.triangles, attempt.draft) && acceptable(attempt.draft);
        };
        if (batch.size() > 1)
          tbb::parallel_for(std::size_t(0), batch.size(),
                            [&](std::size_t i) { evaluate(batch[i]); });
        else if (!batch.empty())
          evaluate(batch[0]);
        for (Try& attempt : batch) {
          if (used[attempt.a] || used[attempt.b]) continue;
          if (!attempt.ok) {
            failed.insert(std::move(attempt.key));
            continue;
          }
          drafts[start + attempt.a] = std::move(attempt.draft);
          gone[attempt.b] = 1;
          used[attempt.a] = used[attempt.b] = 1;
          merged = true;
        }
      }
      if (!merged) return;
      std::size_t out = start;
      for (std::size_t p = 0; p < n; ++p)
        if (!gone[p]) {
          if (out != start + p) drafts[out] = std::move(drafts[start + p]);
          ++out;
        }
      drafts.resize(out);
    }
  }

  // The pairs of pieces (drafts from `start` on, by their index from there) that share edges,
  // as (-shared edges, lower piece, higher piece), sorted: most shared first.
  std::vector<std::tuple<int, std::uint32_t, std::uint32_t>> sharedEdgePairs(
      const std::vector<ChartInProgress>& drafts, std::size_t start) {
    const std::size_t n = drafts.size() - start;
    std::vector<std::int32_t>& pieceOf = marks_.local();
    if (pieceOf.empty()) pieceOf.assign(scene_.triangles.size(), -1);
    for (std::size_t p = 0; p < n; ++p)
      for (std::uint32_t t : drafts[start + p].triangles) pieceOf[t] = static_cast<std::int32_t>(p);
    std::vector<std::uint64_t> crossings;  // (lower piece << 32 | higher piece), one per edge
    for (std::size_t p = 0; p < n; ++p)
      for (std::uint32_t t : drafts[start + p].triangles)
        for (int e = 0; e < 3; ++e) {
          const std::int32_t u = adjacency_.neighbour[t][e];
          if (u < 0 || pieceOf[u] <= static_cast<std::int32_t>(p)) continue;
          crossings.push_back(static_cast<std::uint64_t>(p) << 32 |
                              static_cast<std::uint32_t>(pieceOf[u]));
        }
    for (std::size_t p = 0; p < n; ++p)
      for (std::uint32_t t : drafts[start + p].triangles) pieceOf[t] = -1;
    std::sort(crossings.begin(), crossings.end());
    std::vector<std::tuple<int, std::uint32_t, std::uint32_t>> pairs;
    for (std::size_t i = 0; i < crossings.size();) {
      std::size_t end = i + 1;
      while (end < crossings.size() && crossings[end] == crossings[i]) ++end;
      pairs.emplace_back(-static_cast<int>(end - i), static_cast<std::uint32_t>(crossings[i] >> 32),
                         static_cast<std::uint32_t>(crossings[i]));
      i = end;
    }
    std::sort(pairs.begin(), pairs.end());
    return pairs;
  }

  bool lscmDraft(const std::vector<std::uint32_t>& g, ChartInProgress& d) {
    // Welded vertex -> chart vertex, per thread (kNoVertex where unused, and again after each
    // chart); a sliver's own corners in a map of their own.
    constexpr std::uint32_t kNoVertex = UINT32_MAX;
    std::vector<std::uint32_t>& vertexOf = chartVertex_.local();
    if (vertexOf.empty()) vertexOf.assign(scene_.positions.size(), kNoVertex);
    std::unordered_map<std::uint32_t, std::uint32_t> sliverVertexOf;
    std::vector<glm::dvec3> positions;
    std::vector<glm::uvec3> triangles;
    triangles.reserve(g.size());
    std::vector<std::uint32_t> used;
    for (std::uint32_t t : g) {
      glm::uvec3 tri;
      std::uint32_t key[3];
      for (int k = 0; k < 3; ++k) key[k] = adjacency_.weldedVertex[scene_.triangles[t][k]];
      // A sliver whose short edge welded shut keeps its own corners.
      const bool sliver = key[0] == key[1] || key[1] == key[2] || key[0] == key[2];
      for (int k = 0; k < 3; ++k) {
        const auto next = static_cast<std::uint32_t>(positions.size());
        std::uint32_t* slot = &vertexOf[key[k]];
        if (sliver)
          slot = &sliverVertexOf.emplace(scene_.triangles[t][k], kNoVertex).first->second;
        else if (*slot == kNoVertex)
          used.push_back(key[k]);
        if (*slot == kNoVertex) {
          *slot = next;
          positions.push_back(position(t, k));
        }
        tri[k] = *slot;
      }
      triangles.push_back(tri);
    }
    for (std::uint32_t v : used) vertexOf[v] = kNoVertex;
    const std::vector<glm::dvec2> uv = lscm(positions, triangles);
    if (uv.empty()) return false;
    d.triangles = g;
    d.planar = false;
    d.uvs.clear();
    for (const glm::uvec3& tri : triangles)
      for (int k = 0; k < 3; ++k) d.uvs.push_back(uv[tri[k]] * density_[g[0]]);
    return true;
  }

  // LSCM charts must not fold or overlap, and keep density and stretch within bounds: the
  // area-weighted RMS density deviation within maxDensityDeviation, no triangle beyond three
  // times that, and the area-weighted mean stretch within maxStretch.
  bool acceptable(const ChartInProgress& d) {
    double stretchSum = 0.0, areaSum = 0.0, deviationSq = 0.0;
    for (std::size_t i = 0; i < d.triangles.size(); ++i) {
      const std::uint32_t t = d.triangles[i];
      const glm::dvec3 p[3] = {position(t, 0), position(t, 1), position(t, 2)};
      const glm::dvec2* uv = &d.uvs[3 * i];
      const glm::dvec2 e1 = uv[1] - uv[0], e2 = uv[2] - uv[0];
      if (!(e1.x * e2.y - e1.y * e2.x > 0)) return false;  // folded
      const Distortion dist = triangleDistortion(p, uv);
      const double deviation = dist.density() / density_[t] - 1.0;
      if (std::abs(deviation) > 3.0 * options_.maxDensityDeviation) return false;
      deviationSq += deviation * deviation * info_[t].area;
      stretchSum += dist.stretch() * info_[t].area;
      areaSum += info_[t].area;
    }
    if (areaSum > 0 && stretchSum / areaSum > options_.maxStretch) return false;
    if (areaSum > 0 && std::sqrt(deviationSq / areaSum) > options_.maxDensityDeviation)
      return false;
    OverlapGrid grid(d.uvs, d.triangles.size());
    for (std::uint32_t i = 0; i < d.triangles.size(); ++i) {
      if (grid.overlapsInserted(i)) return false;
      grid.insert(i);
    }
    return true;
  }

  // Two halves grown at once from the two triangles furthest apart.
  std::pair<std::vector<std::uint32_t>, std::vector<std::uint32_t>> bisect(
      const std::vector<std::uint32_t>& g) {
    auto centroid = [&](std::uint32_t t) {
      return (position(t, 0) + position(t, 1) + position(t, 2)) / 3.0;
    };
    auto furthest = [&](const glm::dvec3& from) {
      std::uint32_t best = g[0];
      double bestDistance = -1.0;
      for (std::uint32_t t : g) {
        const double d = glm::length(centroid(t) - from);
        if (d > bestDistance) {
          bestDistance = d;
          best = t;
        }
      }
      return best;
    };
    const std::uint32_t a = furthest(centroid(g[0]));
    const std::uint32_t b = furthest(centroid(a));
    // Groups are bisected on several threads at once, each with its own marks.
    std::vector<std::int32_t>& member = marks_.local();
    if (member.empty()) member.assign(scene_.triangles.size(), -1);
    for (std::uint32_t t : g) member[t] = 0;  // in the group, unclaimed
    std::deque<std::uint32_t> queue[2] = {{a}, {b}};
    std::vector<std::uint32_t> half[2];
    member[a] = 1;
    member[b] = 2;
    while (!queue[0].empty() || !queue[1].empty()) {
      for (int side = 0; side < 2; ++side) {
        if (queue[side].empty()) continue;
        const std::uint32_t t = queue[side].front();
        queue[side].pop_front();
        half[side].push_back(t);
        for (int e = 0; e < 3; ++e) {
          const std::int32_t u = adjacency_.neighbour[t][e];
          if (u < 0 || member[u] != 0) continue;
          member[u] = side + 1;
          queue[side].push_back(static_cast<std::uint32_t>(u));
        }
      }
    }
    // Anything not reached (the group was grown connected, so only through a chart-local
    // disconnection) joins the first half.
    for (std::uint32_t t : g)
      if (member[t] == 0) half[0].push_back(t);
    for (std::uint32_t t : g) member[t] = -1;
    if (half[1].empty()) {  // cannot happen for a connected group of 2+; keep progress anyway
      half[1].push_back(half[0].back());
      half[0].pop_back();
    }
    return {std::move(half[0]), std::move(half[1])};
  }

  const Scene& scene_;
  const UnwrapOptions& options_;
  Adjacency adjacency_;  // with the primitives of each object joined (linkObjects)
  std::vector<std::vector<std::uint32_t>> objects_;  // instances per object (objectsOf)
  std::vector<std::uint32_t> slot_;                  // scratch: surface slot per triangle
  std::vector<TriangleInfo> info_;
  std::vector<std::int32_t> member_;  // scratch: -1 outside the group being worked on
  tbb::enumerable_thread_specific<std::vector<std::int32_t>> marks_;         // the same, per thread
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> chartVertex_;  // lscmDraft's
  std::vector<std::uint8_t> assigned_;  // triangle already in a chart
  std::vector<double> density_;         // per triangle: texels per metre for its object
};

}  // namespace

Charts unwrap(const Scene& scene, const UnwrapOptions& options) {
  if (!(options.texelsPerUnit > 0) || !std::isfinite(options.texelsPerUnit))
    throw OptionsError("UnwrapOptions::texelsPerUnit",
                       fmt::format("UnwrapOptions::texelsPerUnit must be a positive number, not {}",
                                   options.texelsPerUnit));
  if (!(options.planarConeDegrees >= 0 && options.planarConeDegrees < 90) ||
      !(options.curvedConeDegrees > 0 && options.curvedConeDegrees < 180))
    throw OptionsError("UnwrapOptions::planarConeDegrees",
                       "UnwrapOptions::planarConeDegrees must lie in [0, 90) and "
                       "UnwrapOptions::curvedConeDegrees in (0, 180)");
  LB_CHECK(scene.triangleDegenerate.size() == scene.triangles.size())
      << "the scene was not finished by a loader (no degenerate-triangle flags)";
  return Unwrapper(scene, options).run();
}

}  // namespace lightbake

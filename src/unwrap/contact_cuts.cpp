// Contact cuts: where another surface meets or passes through a triangle, the triangle is split
// along that line and the edges on it are marked, so that charts end where a wall stands on a
// floor. A chart that ran on under the wall would give the texels of both rooms one grid, and a
// bilinear lookup within a texel of the wall would mix the lit room's texel into the dark one
// (up to a third of its light at 4 texels/m); cut charts are padded apart in the atlas instead.
//
// Per receiving triangle T (in T's plane, 2D):
//  1. Contacts: every other triangle S near T (a tree over triangle bounds) that touches
//     or crosses T's plane, reaching T's front side, meets it along a segment; clipped to T, a
//     segment on one of T's edges marks that edge (unless S is T's neighbour across it: a fold),
//     one through T's inside is a cut.
//  2. Pieces: T's polygon is split by each cut's line, but only the convex pieces the cut's
//     segment passes through, so a ring of cuts (a cylinder standing on a floor) makes a piece
//     per segment, not a grid of lines across the triangle.
//  3. T-junctions: the points where cuts end on T's edges are shared with the triangles across
//     those edges (keyed by the edge's end positions), which insert them too; a polygon with
//     points along its sides is fanned from a corner that sees them all, or from its centroid.
//  4. The scene's arrays are rebuilt instance by instance (each keeps contiguous ranges); new
//     vertices record the blend of T's corners they lie at (Scene::vertexBlend).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <tuple>
#include <unordered_map>
#include <vector>

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <lightbake/error.h>
#include <lightbake/unwrap.h>

#include "core/check.h"
#include "geometry/adjacency.h"
#include "geometry/degenerate.h"
#include "unwrap/hidden_pieces.h"

namespace lightbake {
namespace {

// Contact tolerance: 0.1 mm, or this fraction of the scene's diagonal when that is larger.
constexpr double kTouchMetres = 1e-4;
constexpr double kTouchFraction = 1e-6;
// A triangle whose bounds cover more cells than this of a grid of kCellTriangles median
// triangles a cell is tested against every receiver by its bounds instead of being kept in the
// broad phase's tree (whose nodes it would all widen).
constexpr std::size_t kMaxCellsPerTriangle = 512;
constexpr double kCellTriangles = 8.0;
// Leaves of the broad phase's tree hold at most this many triangles; the halves of a node over
// at least kParallelNode are built at once.
constexpr std::size_t kLeafTriangles = 8;
constexpr std::size_t kParallelNode = 4096;
// Receivers are taken in groups of neighbours of at most this many (a subtree of the tree).
constexpr std::size_t kGroupTriangles = 16;
// A contact shorter than this many texels of the receiver is left uncut: light crossing it
// reaches less than a texel's area, while each cut costs a chart border, padding and triangles
// (on zdm2 at 8 texels/m, cutting every contact gives 55% more charts; this, 8%).
constexpr double kMinContactTexels = 1.0;
// A contact along an edge is at least this many tolerances long.
constexpr double kEdgeContactTolerances = 8.0;

using Bary = glm::dvec3;

struct Segment {
  glm::dvec2 a, b;  // in T's plane
};

// Step 1's result for one receiver.
struct Contacts {
  std::uint8_t edgeMarks = 0;  // bit e: a contact lies along T's edge e
  std::vector<Segment> cuts;   // contacts through T's inside
};

// T's plane: origin at corner 0, u along edge 0, v = n x u; corners in 2D run counter-clockwise.
struct Frame {
  glm::dvec3 origin{0.0}, u{0.0}, v{0.0}, n{0.0};
  glm::dvec2 corner[3];
  glm::dvec2 to2d(const glm::dvec3& p) const {
    return {glm::dot(p - origin, u), glm::dot(p - origin, v)};
  }
  glm::dvec2 at(const Bary& b) const { return b.x * corner[0] + b.y * corner[1] + b.z * corner[2]; }
};

double cross2(const glm::dvec2& a, const glm::dvec2& b) {
  return a.x * b.y - a.y * b.x;
}

// Lexicographic order of positions: an edge's canonical direction, the same from both sides.
bool positionLess(const glm::vec3& a, const glm::vec3& b) {
  return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
}

struct PositionPairKey {
  float v[6];
  bool operator==(const PositionPairKey& o) const {
    for (int i = 0; i < 6; ++i)
      if (!(v[i] == o.v[i])) return false;
    return true;
  }
};

// Equal keys (by ==: -0 and +0 alike) hash alike.
struct PositionPairHash {
  std::size_t operator()(const PositionPairKey& k) const {
    std::uint64_t h = 0;
    for (float f : k.v) {
      std::uint32_t bits = 0;
      if (f != 0.0f) std::memcpy(&bits, &f, sizeof bits);
      h = (h ^ bits) * 0x100000001B3ull;  // FNV-1a's prime, a word at a time
    }
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

class ContactCutter {
 public:
  ContactCutter(Scene& scene, double texelsPerUnit)
      : scene_(scene), adjacency_(buildAdjacency(scene)) {
    glm::vec3 lo, hi;
    scene.bounds(lo, hi);
    const double diagonal = glm::length(glm::dvec3(hi) - glm::dvec3(lo));
    eps_ = std::max(kTouchMetres, kTouchFraction * (std::isfinite(diagonal) ? diagonal : 0.0));
    const std::size_t n = scene.triangles.size();
    normals_.resize(n);
    minLength_.resize(n);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t t) {
      if (scene.triangleDegenerate[t]) return;
      minLength_[t] = kMinContactTexels /
                      (texelsPerUnit * scene.instances[scene.triangleInstance[t]].texelScale);
      normals_[t] = frameOf(t).n;
    });
  }

  ContactCuts run() {
    const std::size_t n = scene_.triangles.size();
    std::vector<Contacts> contacts(n);
    buildTree();
    // Receivers in the tree's order (neighbours one after another), then the large ones; each
    // one's contacts depend on it alone.
    // The tree's receivers go in groups (subtrees of neighbours): one traversal lists what lies
    // near the group, and each receiver then tests those boxes against its own.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> groups;  // ranges of entries_
    if (!nodes_.empty()) collectGroups(0, groups);
    tbb::parallel_for(std::size_t(0), groups.size() + large_.size(), [&](std::size_t g) {
      if (g >= groups.size()) {
        const std::uint32_t t = large_[g - groups.size()];
        contacts[t] = findContacts(t, [&](auto f) { forEachCandidate(t, f); });
        return;
      }
      const auto [begin, end] = groups[g];
      Box around = entries_[begin].box;
      for (std::uint32_t i = begin + 1; i < end; ++i) {
        around.lo = glm::min(around.lo, entries_[i].box.lo);
        around.hi = glm::max(around.hi, entries_[i].box.hi);
      }
      std::vector<std::uint32_t> near;
      forEachEntryNear(around, [&](std::uint32_t i) { near.push_back(i); });
      for (std::uint32_t r = begin; r < end; ++r) {
        const std::uint32_t t = entries_[r].triangle;
        const Box& box = entries_[r].box;
        contacts[t] = findContacts(t, [&](auto f) {
          forEachLarge(t, f);
          for (std::uint32_t i : near) {
            const Entry& entry = entries_[i];
            if (entry.triangle != t && box.overlaps(entry.box)) f(entry.triangle, entry.corner);
          }
        });
      }
    });
    pieces_.assign(n, {});
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t t) {
      if (!contacts[t].cuts.empty()) pieces_[t] = cutPieces(t, contacts[t].cuts);
    });
    ContactCuts stats;
    for (std::size_t t = 0; t < n; ++t) {
      if (pieces_[t].size() > 1) ++stats.trianglesCut;
      for (const auto& piece : pieces_[t]) registerEdgePoints(t, piece);
    }
    mergeEdgePoints();
    markEdgesWithPoints();
    rebuild(contacts, stats);
    return stats;
  }

 private:
  glm::dvec3 corner(std::size_t t, int k) const {
    return glm::dvec3(scene_.positions[scene_.triangles[t][k]]);
  }

  // T's frame, worked out where it is needed (once per receiver): keeping one for every
  // triangle (144 bytes each) cost more to write and read back than this.
  Frame frameOf(std::size_t t) const {
    Frame f;
    const glm::dvec3 a = corner(t, 0), b = corner(t, 1), c = corner(t, 2);
    f.origin = a;
    f.n = glm::normalize(glm::cross(b - a, c - a));
    f.u = glm::normalize(b - a);
    f.v = glm::cross(f.n, f.u);
    for (int k = 0; k < 3; ++k) f.corner[k] = f.to2d(corner(t, k));
    return f;
  }

  // ---- 1. contacts --------------------------------------------------------------------------
  struct Box {
    glm::dvec3 lo, hi;
    bool overlaps(const Box& o) const {
      return lo.x <= o.hi.x && o.lo.x <= hi.x && lo.y <= o.hi.y && o.lo.y <= hi.y &&
             lo.z <= o.hi.z && o.lo.z <= hi.z;
    }
  };

  Box boxOf(std::size_t t) const {
    Box b{glm::min(glm::min(corner(t, 0), corner(t, 1)), corner(t, 2)),
          glm::max(glm::max(corner(t, 0), corner(t, 1)), corner(t, 2))};
    b.lo -= eps_;
    b.hi += eps_;
    return b;
  }

  glm::ivec3 cellOf(const glm::dvec3& p) const {
    return glm::clamp(glm::ivec3(glm::floor((p - gridLo_) / cell_)), glm::ivec3(0), dims_ - 1);
  }

  // The broad phase. Triangles whose bounds span more than kMaxCellsPerTriangle cells of a grid
  // sized from the median triangle are tested against every receiver by their bounds; the rest
  // sit in a bounding-volume hierarchy (median splits along the longest axis of the boxes'
  // centres, kLeafTriangles a leaf, each leaf's boxes side by side). A query lists
  // exactly the triangles whose box overlaps the receiver's, as testing every box would.
  // A box in floats, rounded outwards: overlapping ones are a superset of the double boxes'
  // overlaps, so that the tree's nodes (half the bytes) only prune what the exact test would.
  struct FloatBox {
    glm::vec3 lo, hi;
    explicit FloatBox(const Box& b = {}) {
      for (int k = 0; k < 3; ++k) {
        lo[k] = static_cast<float>(b.lo[k]);
        if (static_cast<double>(lo[k]) > b.lo[k]) lo[k] = std::nextafter(lo[k], -INFINITY);
        hi[k] = static_cast<float>(b.hi[k]);
        if (static_cast<double>(hi[k]) < b.hi[k]) hi[k] = std::nextafter(hi[k], INFINITY);
      }
    }
    bool overlaps(const FloatBox& o) const {
      return lo.x <= o.hi.x && o.lo.x <= hi.x && lo.y <= o.hi.y && o.lo.y <= hi.y &&
             lo.z <= o.hi.z && o.lo.z <= hi.z;
    }
  };

  // A leaf's entry: the triangle, its box and its corners side by side.
  struct Entry {
    Box box;
    glm::vec3 corner[3];
    std::uint32_t triangle;
  };

  struct Node {
    FloatBox box;
    std::uint32_t first = 0;  // a leaf: its first entry in order_; an inner node: its second child
    std::uint32_t count = 0;  // a leaf: its triangles; 0 for an inner node (first child: next)
  };

  void buildTree() {
    const std::size_t n = scene_.triangles.size();
    boxes_.resize(n);
    glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
    std::vector<double> sizes;
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t t) {
      if (!scene_.triangleDegenerate[t]) boxes_[t] = boxOf(t);
    });
    for (std::size_t t = 0; t < n; ++t) {
      if (scene_.triangleDegenerate[t]) continue;
      lo = glm::min(lo, boxes_[t].lo);
      hi = glm::max(hi, boxes_[t].hi);
      const glm::dvec3 d = boxes_[t].hi - boxes_[t].lo;
      sizes.push_back(std::max({d.x, d.y, d.z}));
    }
    if (sizes.empty()) return;
    gridLo_ = lo;
    const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, eps_});
    // Cells sized from the median triangle (a level is surfaces, not a volume), at most 256 a
    // side.
    std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 2, sizes.end());
    cell_ = std::clamp(kCellTriangles * sizes[sizes.size() / 2], extent / 256.0, extent);
    dims_ = glm::max(glm::ivec3(glm::ceil((hi - lo) / cell_)), glm::ivec3(1));
    for (std::size_t t = 0; t < n; ++t) {
      if (scene_.triangleDegenerate[t]) continue;
      const glm::ivec3 span = cellOf(boxes_[t].hi) - cellOf(boxes_[t].lo) + 1;
      const bool large = static_cast<std::size_t>(span.x) * span.y * span.z > kMaxCellsPerTriangle;
      (large ? large_ : order_).push_back(static_cast<std::uint32_t>(t));
    }
    if (order_.empty()) return;
    items_.resize(order_.size());
    for (std::size_t i = 0; i < order_.size(); ++i) {
      const Box& b = boxes_[order_[i]];
      items_[i] = {b.lo + b.hi, order_[i]};  // twice the centre
    }
    nodes_.resize(nodesFor(order_.size()));
    buildNode(0, order_.size(), 0);
    for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = items_[i].triangle;
    std::vector<Item>().swap(items_);
    entries_.resize(order_.size());
    tbb::parallel_for(std::size_t(0), order_.size(), [&](std::size_t i) {
      const std::uint32_t t = order_[i];
      entries_[i].box = boxes_[t];
      for (int k = 0; k < 3; ++k) entries_[i].corner[k] = scene_.positions[scene_.triangles[t][k]];
      entries_[i].triangle = t;
    });
    setBoxes(0);
  }

  // Nodes of the tree over `count` entries: where each subtree's nodes go is known before it is
  // built, so that both halves of a large node can be built at once.
  static std::size_t nodesFor(std::size_t count) {
    return count <= kLeafTriangles ? 1 : 1 + nodesFor(count / 2) + nodesFor(count - count / 2);
  }

  // Node `index`, over items_[begin, end), and those below it (their boxes: setBoxes).
  void buildNode(std::size_t begin, std::size_t end, std::size_t index) {
    Node& node = nodes_[index];
    if (end - begin <= kLeafTriangles) {
      node.first = static_cast<std::uint32_t>(begin);
      node.count = static_cast<std::uint32_t>(end - begin);
      return;
    }
    glm::dvec3 lo = items_[begin].centre, hi = lo;
    for (std::size_t i = begin + 1; i < end; ++i) {
      lo = glm::min(lo, items_[i].centre);
      hi = glm::max(hi, items_[i].centre);
    }
    const glm::dvec3 spread = hi - lo;
    const int axis =
        spread.x >= spread.y && spread.x >= spread.z ? 0 : (spread.y >= spread.z ? 1 : 2);
    const std::size_t mid = begin + (end - begin) / 2;
    std::nth_element(items_.begin() + static_cast<std::ptrdiff_t>(begin),
                     items_.begin() + static_cast<std::ptrdiff_t>(mid),
                     items_.begin() + static_cast<std::ptrdiff_t>(end),
                     [axis](const Item& a, const Item& b) {
                       return a.centre[axis] < b.centre[axis] ||
                              (a.centre[axis] == b.centre[axis] && a.triangle < b.triangle);
                     });
    const std::size_t second = index + 1 + nodesFor(mid - begin);
    node.first = static_cast<std::uint32_t>(second);
    if (end - begin >= kParallelNode)
      tbb::parallel_invoke([&] { buildNode(begin, mid, index + 1); },
                           [&] { buildNode(mid, end, second); });
    else {
      buildNode(begin, mid, index + 1);
      buildNode(mid, end, second);
    }
  }

  // Each node's box from its leaves' boxes, bottom up; returns node `index`'s.
  Box setBoxes(std::uint32_t index) {
    Node& node = nodes_[index];
    Box box;
    if (node.count > 0) {
      box = entries_[node.first].box;
      for (std::uint32_t i = node.first + 1; i < node.first + node.count; ++i) {
        box.lo = glm::min(box.lo, entries_[i].box.lo);
        box.hi = glm::max(box.hi, entries_[i].box.hi);
      }
    } else {
      Box second;
      if (nodes_.size() - index >= kParallelNode / kLeafTriangles)
        tbb::parallel_invoke([&] { box = setBoxes(index + 1); },
                             [&] { second = setBoxes(node.first); });
      else {
        box = setBoxes(index + 1);
        second = setBoxes(node.first);
      }
      box.lo = glm::min(box.lo, second.lo);
      box.hi = glm::max(box.hi, second.hi);
    }
    node.box = FloatBox(box);
    return box;
  }

  // Calls f(s, corners) for each other non-degenerate triangle S whose box overlaps T's (in no
  // particular order), with S's corners.
  template <typename F>
  void forEachCandidate(std::uint32_t t, F f) const {
    forEachLarge(t, f);
    forEachEntryNear(boxes_[t], [&](std::uint32_t i) {
      const Entry& entry = entries_[i];
      if (entry.triangle != t) f(entry.triangle, entry.corner);
    });
  }

  // The large triangles' part of forEachCandidate.
  template <typename F>
  void forEachLarge(std::uint32_t t, F f) const {
    const Box& box = boxes_[t];
    for (std::uint32_t s : large_)
      if (s != t && box.overlaps(boxes_[s])) {
        const glm::vec3 corners[3] = {scene_.positions[scene_.triangles[s][0]],
                                      scene_.positions[scene_.triangles[s][1]],
                                      scene_.positions[scene_.triangles[s][2]]};
        f(s, corners);
      }
  }

  // Calls f(i) for each entry of the tree whose box overlaps `box`.
  template <typename F>
  void forEachEntryNear(const Box& box, F f) const {
    if (nodes_.empty()) return;
    const FloatBox rounded(box);
    std::uint32_t stack[64];  // a median split's tree is at most 33 deep
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const std::uint32_t index = stack[--top];
      const Node& node = nodes_[index];
      if (!rounded.overlaps(node.box)) continue;
      if (node.count == 0) {
        stack[top++] = node.first;
        stack[top++] = index + 1;
        continue;
      }
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i)
        if (box.overlaps(entries_[i].box)) f(i);
    }
  }

  // The ranges of entries_ under the largest subtrees below node `index` of at most
  // kGroupTriangles entries, in order; returns node `index`'s range.
  std::pair<std::uint32_t, std::uint32_t> collectGroups(
      std::uint32_t index, std::vector<std::pair<std::uint32_t, std::uint32_t>>& groups) const {
    const Node& node = nodes_[index];
    if (node.count > 0) {
      groups.emplace_back(node.first, node.first + node.count);
      return groups.back();
    }
    const std::size_t mark = groups.size();
    const auto first = collectGroups(index + 1, groups);
    const auto second = collectGroups(node.first, groups);
    const std::pair<std::uint32_t, std::uint32_t> range{first.first, second.second};
    if (range.second - range.first <= kGroupTriangles) {
      groups.resize(mark);
      groups.push_back(range);
    }
    return range;
  }

  // Where S meets T's plane, in T's 2D frame; false when it does not (or only at a point).
  bool meeting(std::uint32_t t, const Frame& f, std::uint32_t s, const glm::vec3* corners,
               Segment& out) const {
    double d[3];
    glm::dvec3 p[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = glm::dvec3(corners[k]);
      d[k] = glm::dot(p[k] - f.origin, f.n);
    }
    const double lo = std::min({d[0], d[1], d[2]}), hi = std::max({d[0], d[1], d[2]});
    if (hi <= eps_ && lo >= -eps_) return false;  // coplanar: the same surface, or lying on it
    if (lo > eps_ || hi < -eps_) return false;    // all on one side
    const bool twoSided = scene_.materials[scene_.triangleMaterial[t]].doubleSided;
    if (!(hi > eps_ || (twoSided && lo < -eps_))) return false;  // only behind T
    glm::dvec3 points[6];
    int count = 0;
    for (int k = 0; k < 3; ++k) {
      const int j = (k + 1) % 3;
      if (std::abs(d[k]) <= eps_) points[count++] = p[k];
      if ((d[k] > eps_ && d[j] < -eps_) || (d[k] < -eps_ && d[j] > eps_))
        points[count++] = p[k] + (p[j] - p[k]) * (d[k] / (d[k] - d[j]));
    }
    if (count < 2) return false;
    const glm::dvec3 along = glm::cross(f.n, normals_[s]);
    if (glm::length(along) < 1e-9) return false;
    int first = 0, last = 0;
    for (int k = 1; k < count; ++k) {
      if (glm::dot(points[k], along) < glm::dot(points[first], along)) first = k;
      if (glm::dot(points[k], along) > glm::dot(points[last], along)) last = k;
    }
    out = {f.to2d(points[first]), f.to2d(points[last])};
    return glm::length(out.b - out.a) > eps_;
  }

  // Clips a segment to a convex counter-clockwise polygon of `count` edges grown by `grow`
  // (shrunk when negative); false when less than eps_ of it is left. edge(i, from, along, len)
  // gives edge i's start, vector and length.
  template <typename Edge>
  bool clipToEdges(std::size_t count, Edge edge, Segment& seg, double grow) const {
    double t0 = 0.0, t1 = 1.0;
    const glm::dvec2 d = seg.b - seg.a;
    for (std::size_t i = 0; i < count; ++i) {
      glm::dvec2 from, e;
      double len = 0.0;
      edge(i, from, e, len);
      if (len == 0.0) continue;
      // Inside: cross(e, p - from) / len >= -grow.
      const double at = cross2(e, seg.a - from) / len + grow;
      const double rate = cross2(e, d) / len;
      if (rate == 0.0) {
        if (at < 0.0) return false;
        continue;
      }
      const double hit = -at / rate;
      if (rate > 0.0)
        t0 = std::max(t0, hit);
      else
        t1 = std::min(t1, hit);
      if (t0 >= t1) return false;
    }
    const Segment clipped{seg.a + t0 * d, seg.a + t1 * d};
    if (glm::length(clipped.b - clipped.a) <= eps_) return false;
    seg = clipped;
    return true;
  }

  template <typename Polygon>
  bool clip(const Polygon& polygon, Segment& seg, double grow) const {
    return clipToEdges(
        polygon.size(),
        [&](std::size_t i, glm::dvec2& from, glm::dvec2& along, double& len) {
          from = polygon[i];
          along = polygon[(i + 1) % polygon.size()] - polygon[i];
          len = glm::length(along);
        },
        seg, grow);
  }

  // T's outline in its frame, each edge's vector and length worked out once for the receiver
  // (the same values clip and edgeAlong would work out for each candidate).
  struct Outline {
    glm::dvec2 from[3], along[3];
    double length[3];
    explicit Outline(const Frame& f) {
      for (int e = 0; e < 3; ++e) {
        from[e] = f.corner[e];
        along[e] = f.corner[(e + 1) % 3] - f.corner[e];
        length[e] = glm::length(along[e]);
      }
    }
  };

  // clip, to T's outline.
  bool clip(const Outline& outline, Segment& seg, double grow) const {
    return clipToEdges(
        3,
        [&](std::size_t i, glm::dvec2& from, glm::dvec2& along, double& len) {
          from = outline.from[i];
          along = outline.along[i];
          len = outline.length[i];
        },
        seg, grow);
  }

  // The edge of T the segment lies along, or -1. A line through one of T's corners runs within
  // eps_ of both edges there for a few eps_: a contact along an edge is longer than that.
  int edgeAlong(const Outline& outline, const Segment& seg) const {
    if (glm::length(seg.b - seg.a) < kEdgeContactTolerances * eps_) return -1;
    for (int e = 0; e < 3; ++e) {
      const glm::dvec2 a = outline.from[e], ab = outline.along[e];
      const double len = outline.length[e];
      if (std::abs(cross2(ab, seg.a - a)) / len <= eps_ &&
          std::abs(cross2(ab, seg.b - a)) / len <= eps_)
        return e;
    }
    return -1;
  }

  // T's contacts; `forEach(f)` calls f(s, corners) for each candidate S (forEachCandidate).
  template <typename ForEach>
  Contacts findContacts(std::uint32_t t, ForEach forEach) const {
    Contacts c;
    const Frame f = frameOf(t);
    const Outline outline(f);
    std::vector<std::pair<std::uint32_t, Segment>> cuts;  // by the triangle S that makes each
    forEach([&](std::uint32_t s, const glm::vec3* corners) {
      Segment seg;
      if (!meeting(t, f, s, corners, seg) || !clip(outline, seg, eps_)) return;
      if (glm::length(seg.b - seg.a) < minLength_[t]) return;
      const int e = edgeAlong(outline, seg);
      if (e >= 0) {
        if (adjacency_.neighbour[t][e] != static_cast<std::int32_t>(s)) c.edgeMarks |= 1u << e;
        return;
      }
      // A cut runs through T's inside, not only near its outline (or a corner).
      Segment inside = seg;
      if (clip(outline, inside, -eps_)) cuts.emplace_back(s, seg);
    });
    // The cuts in the order of the triangles that make them.
    std::sort(cuts.begin(), cuts.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [s, seg] : cuts) c.cuts.push_back(seg);
    return c;
  }

  // ---- 2. pieces ----------------------------------------------------------------------------
  using Piece = std::vector<Bary>;  // convex, counter-clockwise

  std::vector<Piece> cutPieces(std::size_t t, const std::vector<Segment>& cuts) const {
    const Frame f = frameOf(t);
    std::vector<Piece> pieces{{Bary(1, 0, 0), Bary(0, 1, 0), Bary(0, 0, 1)}};
    for (const Segment& cut : cuts) {
      const glm::dvec2 dir = glm::normalize(cut.b - cut.a);
      std::vector<Piece> next;
      for (Piece& piece : pieces) {
        std::vector<glm::dvec2> outline;
        for (const Bary& b : piece) outline.push_back(f.at(b));
        Segment inside = cut;
        std::vector<double> side;
        bool above = false, below = false;
        if (clip(outline, inside, eps_)) {
          for (const glm::dvec2& p : outline) {
            side.push_back(cross2(dir, p - cut.a));
            above |= side.back() > eps_;
            below |= side.back() < -eps_;
          }
        }
        if (!(above && below)) {
          next.push_back(std::move(piece));
          continue;
        }
        for (double sign : {1.0, -1.0}) {
          Piece half;
          for (std::size_t i = 0; i < piece.size(); ++i) {
            const std::size_t j = (i + 1) % piece.size();
            if (sign * side[i] >= -eps_) half.push_back(piece[i]);
            // Computed from i to j in the piece's own order, so both halves get the same point.
            const double si = side[i], sj = side[j];
            if ((si > eps_ && sj < -eps_) || (si < -eps_ && sj > eps_)) {
              const double w = si / (si - sj);
              half.push_back(
                  exactOnEdges(piece[i] + (piece[j] - piece[i]) * w, piece[i], piece[j]));
            }
          }
          if (half.size() >= 3) next.push_back(std::move(half));
        }
      }
      pieces = std::move(next);
    }
    mendInnerJunctions(f, pieces);
    return pieces;
  }

  // A later cut splits only the pieces its segment crosses, so its end can fall on the side of
  // a piece it did not split: that piece takes the point too (the same bits), so that the pieces
  // still meet edge to edge.
  static void mendInnerJunctions(const Frame& f, std::vector<Piece>& pieces) {
    std::vector<Bary> points;
    for (const Piece& piece : pieces) points.insert(points.end(), piece.begin(), piece.end());
    std::sort(points.begin(), points.end(), [](const Bary& a, const Bary& b) {
      return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
    });
    points.erase(std::unique(points.begin(), points.end()), points.end());
    for (Piece& piece : pieces) {
      Piece mended;
      for (std::size_t i = 0; i < piece.size(); ++i) {
        const Bary& a = piece[i];
        const Bary& b = piece[(i + 1) % piece.size()];
        mended.push_back(a);
        const glm::dvec2 pa = f.at(a), pb = f.at(b);
        const glm::dvec2 d = pb - pa;
        const double len2 = glm::dot(d, d);
        std::vector<std::pair<double, Bary>> on;
        for (const Bary& p : points) {
          if (p == a || p == b) continue;
          const glm::dvec2 q = f.at(p) - pa;
          const double along = glm::dot(q, d) / len2;
          if (along <= 1e-9 || along >= 1.0 - 1e-9) continue;
          if (std::abs(cross2(d, q)) > 1e-9 * len2) continue;
          on.emplace_back(along, p);
        }
        std::sort(on.begin(), on.end(),
                  [](const auto& x, const auto& y) { return x.first < y.first; });
        for (const auto& [along, p] : on) mended.push_back(p);
      }
      piece = std::move(mended);
    }
  }

  // A point between two points on one of T's edges stays exactly on it (its third weight 0).
  static Bary exactOnEdges(Bary p, const Bary& a, const Bary& b) {
    for (int k = 0; k < 3; ++k)
      if (a[k] == 0.0 && b[k] == 0.0) p[k] = 0.0;
    const double sum = p.x + p.y + p.z;
    return p / sum;
  }

  // ---- 3. T-junctions -----------------------------------------------------------------------
  // T's edge e as the key both its sides agree on, with the position where t = 0.
  PositionPairKey edgeKey(std::size_t t, int e, bool& reversed) const {
    const glm::vec3 a = scene_.positions[scene_.triangles[t][e]];
    const glm::vec3 b = scene_.positions[scene_.triangles[t][(e + 1) % 3]];
    reversed = positionLess(b, a);
    const glm::vec3& lo = reversed ? b : a;
    const glm::vec3& hi = reversed ? a : b;
    return {{lo.x, lo.y, lo.z, hi.x, hi.y, hi.z}};
  }

  // The edge a point of T lies on (its weight of the corner opposite is 0 and it is no corner),
  // or -1; `along` is its weight of the edge's far corner.
  static int edgeOfPoint(const Bary& b, double& along) {
    for (int e = 0; e < 3; ++e) {
      const int opposite = (e + 2) % 3, end = (e + 1) % 3;
      if (b[opposite] == 0.0 && b[e] != 0.0 && b[end] != 0.0) {
        along = b[end];
        return e;
      }
    }
    return -1;
  }

  void registerEdgePoints(std::size_t t, const Piece& piece) {
    for (const Bary& b : piece) {
      double along;
      const int e = edgeOfPoint(b, along);
      if (e < 0) continue;
      bool reversed;
      const PositionPairKey key = edgeKey(t, e, reversed);
      edgePoints_[key].push_back(reversed ? 1.0 - along : along);
    }
  }

  // Points closer than eps_ along an edge are one point (the first in order).
  void mergeEdgePoints() {
    for (auto& [key, ts] : edgePoints_) {
      std::sort(ts.begin(), ts.end());
      const double length = glm::length(glm::dvec3(key.v[3], key.v[4], key.v[5]) -
                                        glm::dvec3(key.v[0], key.v[1], key.v[2]));
      const double gap = length > 0 ? eps_ / length : 1.0;
      std::vector<double> kept;
      for (double v : ts)
        if (v > gap && v < 1.0 - gap && (kept.empty() || v - kept.back() > gap)) kept.push_back(v);
      ts = std::move(kept);
    }
  }

  // edgesWithPoints_ from the merged points: a triangle that is not cut and holds none on its
  // edges stays as it is.
  void markEdgesWithPoints() {
    const std::size_t n = scene_.triangles.size();
    edgesWithPoints_.assign(n, 0);
    if (edgePoints_.empty()) return;
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t t) {
      if (scene_.triangleDegenerate[t]) return;
      for (int e = 0; e < 3; ++e) {
        bool reversed;
        auto it = edgePoints_.find(edgeKey(t, e, reversed));
        if (it != edgePoints_.end() && !it->second.empty())
          edgesWithPoints_[t] |= static_cast<std::uint8_t>(1u << e);
      }
    });
  }

  // The merged point of T's edge e that `along` (T's own direction) became: the nearest one
  // kept, or the nearer end when it was dropped there.
  double snapped(std::size_t t, int e, double along) const {
    bool reversed;
    auto it = edgePoints_.find(edgeKey(t, e, reversed));
    const double v = reversed ? 1.0 - along : along;
    double best = v < 0.5 ? 0.0 : 1.0;
    if (it != edgePoints_.end())
      for (double c : it->second)
        if (std::abs(c - v) < std::abs(best - v)) best = c;
    return reversed ? 1.0 - best : best;
  }

  // The piece's outline with its points snapped to the merged ones and the other triangles'
  // points along T's edges inserted in order.
  Piece withEdgePoints(std::size_t t, const Piece& piece) const {
    Piece snappedPiece;
    for (Bary b : piece) {
      double along;
      const int e = edgeOfPoint(b, along);
      if (e >= 0) {
        const double v = snapped(t, e, along);
        b = Bary(0.0);
        b[e] = 1.0 - v;
        b[(e + 1) % 3] = v;
      }
      if (snappedPiece.empty() || snappedPiece.back() != b) snappedPiece.push_back(b);
    }
    while (snappedPiece.size() > 1 && snappedPiece.front() == snappedPiece.back())
      snappedPiece.pop_back();
    Piece out;
    for (std::size_t i = 0; i < snappedPiece.size(); ++i) {
      const Bary& a = snappedPiece[i];
      const Bary& b = snappedPiece[(i + 1) % snappedPiece.size()];
      out.push_back(a);
      for (int e = 0; e < 3; ++e) {
        const int opposite = (e + 2) % 3, end = (e + 1) % 3;
        if (a[opposite] != 0.0 || b[opposite] != 0.0) continue;
        bool reversed;
        auto it = edgePoints_.find(edgeKey(t, e, reversed));
        if (it == edgePoints_.end()) break;
        std::vector<double> between;
        const double from = a[end], to = b[end];
        for (double c : it->second) {
          const double v = reversed ? 1.0 - c : c;
          if ((v - from) * (to - v) > 0.0) between.push_back(v);
        }
        std::sort(between.begin(), between.end());
        if (to < from) std::reverse(between.begin(), between.end());
        for (double v : between) {
          Bary p(0.0);
          p[e] = 1.0 - v;
          p[end] = v;
          out.push_back(p);
        }
        break;
      }
    }
    return out;
  }

  // ---- 4. rebuild ---------------------------------------------------------------------------
  struct NewVertex {
    glm::vec3 position;
    Bary weights;      // of T's corners
    std::uint32_t of;  // T
  };

  // Fan triangles (indices into the outline, counter-clockwise) of a convex outline whose
  // sides may hold points in a straight line; -1 stands for the centroid.
  std::vector<std::array<int, 3>> fan(const std::vector<glm::dvec2>& outline) const {
    const int k = static_cast<int>(outline.size());
    auto straight = [&](int i) {  // the outline runs straight through point i
      const glm::dvec2 a = outline[(i + k - 1) % k], b = outline[i], c = outline[(i + 1) % k];
      return std::abs(cross2(b - a, c - b)) <= 1e-12 * glm::dot(c - a, c - a);
    };
    std::vector<bool> flat(k);
    for (int i = 0; i < k; ++i) flat[i] = straight(i);
    for (int apex = 0; apex < k; ++apex) {
      if (flat[apex]) continue;
      // The sides through the apex must hold no straight-through point: walk both ways to the
      // next corner.
      bool clear = !flat[(apex + 1) % k] && !flat[(apex + k - 1) % k];
      if (!clear) continue;
      std::vector<std::array<int, 3>> out;
      for (int j = 1; j + 1 < k; ++j) out.push_back({apex, (apex + j) % k, (apex + j + 1) % k});
      return out;
    }
    std::vector<std::array<int, 3>> out;
    for (int i = 0; i < k; ++i) out.push_back({-1, i, (i + 1) % k});
    return out;
  }

  // The scene's arrays rebuilt, instance by instance, with the pieces in place of the triangles
  // they came from: every per-vertex and per-triangle array is kept in step.
  void rebuild(const std::vector<Contacts>& contacts, ContactCuts& stats) {
    Scene& s = scene_;
    const bool hasUv1 = !s.texcoords1.empty();
    Scene out;
    auto blendOf = [&](std::uint32_t v) {
      return s.vertexBlend.empty() ? Scene::VertexBlend{{s.sourceVertex[v], 0, 0}, {1, 0, 0}}
                                   : s.vertexBlend[v];
    };
    bool anyNew = !s.vertexBlend.empty();
    std::vector<std::uint8_t> marks;
    reserveLike(out, s, hasUv1);
    marks.reserve(s.triangles.size());
    for (PrimitiveInstance inst : s.instances) {
      const std::uint32_t firstVertex = static_cast<std::uint32_t>(out.positions.size());
      const std::uint32_t firstTriangle = static_cast<std::uint32_t>(out.triangles.size());
      const auto copyRange = [&](auto& to, const auto& from) {
        to.insert(to.end(), from.begin() + inst.firstVertex,
                  from.begin() + inst.firstVertex + inst.vertexCount);
      };
      copyRange(out.positions, s.positions);
      copyRange(out.normals, s.normals);
      copyRange(out.texcoords0, s.texcoords0);
      if (hasUv1) copyRange(out.texcoords1, s.texcoords1);
      copyRange(out.sourceVertex, s.sourceVertex);
      if (!s.vertexBlend.empty())
        copyRange(out.vertexBlend, s.vertexBlend);
      else
        for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v)
          out.vertexBlend.push_back(blendOf(v));
      auto remap = [&](std::uint32_t v) { return v - inst.firstVertex + firstVertex; };
      // New vertices of this instance: on an edge by (lower vertex, upper vertex, weight), inside
      // a triangle by (triangle, weights).
      std::map<std::tuple<std::uint32_t, std::uint32_t, double>, std::uint32_t> onEdge;
      std::map<std::tuple<std::uint32_t, double, double>, std::uint32_t> inside;
      auto addVertex = [&](std::uint32_t t, const Bary& w) -> std::uint32_t {
        const glm::uvec3 tri = s.triangles[t];
        for (int k = 0; k < 3; ++k)
          if (w[k] == 1.0) return remap(tri[k]);
        double along;
        const int e = edgeOfPoint(w, along);
        std::uint32_t* slot = nullptr;
        glm::vec3 position;
        if (e >= 0) {
          // On an edge: from the edge's canonical end, so that both sides get the same bits.
          bool reversed;
          const PositionPairKey key = edgeKey(t, e, reversed);
          const glm::dvec3 lo(key.v[0], key.v[1], key.v[2]), hi(key.v[3], key.v[4], key.v[5]);
          const double v = reversed ? 1.0 - along : along;
          position = glm::vec3(lo + (hi - lo) * v);
          std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
          if (reversed) std::swap(a, b);
          auto [it, fresh] = onEdge.emplace(std::make_tuple(a, b, v), 0u);
          if (!fresh) return it->second;
          slot = &it->second;
        } else {
          position = glm::vec3(w.x * corner(t, 0) + w.y * corner(t, 1) + w.z * corner(t, 2));
          auto [it, fresh] = inside.emplace(std::make_tuple(t, w.x, w.y), 0u);
          if (!fresh) return it->second;
          slot = &it->second;
        }
        *slot = static_cast<std::uint32_t>(out.positions.size());
        appendBlended(out, t, w, position, hasUv1, blendOf);
        ++stats.verticesAdded;
        anyNew = true;
        return *slot;
      };
      for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
        const std::uint8_t ownMarks = static_cast<std::uint8_t>(
            contacts[t].edgeMarks |
            (s.triangleContactEdges.empty() ? 0 : s.triangleContactEdges[t]));
        auto keepAsItWas = [&] {
          emit(
              out, s, t,
              glm::uvec3(remap(s.triangles[t].x), remap(s.triangles[t].y), remap(s.triangles[t].z)),
              s.triangleDegenerate[t] != 0);
          marks.push_back(ownMarks);
        };
        // Not cut and no other triangle's points on its edges: the triangle as it was.
        const bool asItWas =
            s.triangleDegenerate[t] != 0 || (pieces_[t].empty() && edgesWithPoints_[t] == 0);
        if (asItWas) {
          keepAsItWas();
          continue;
        }
        std::vector<Piece> pieces = pieces_[t];
        if (pieces.empty() && !s.triangleDegenerate[t])
          pieces.push_back({Bary(1, 0, 0), Bary(0, 1, 0), Bary(0, 0, 1)});
        bool unchanged = s.triangleDegenerate[t] != 0;
        if (!unchanged && pieces.size() == 1) {
          pieces[0] = withEdgePoints(t, pieces[0]);
          unchanged = pieces[0].size() == 3;
        }
        if (unchanged) {
          keepAsItWas();
          continue;
        }
        if (pieces.size() > 1)
          for (Piece& piece : pieces) piece = withEdgePoints(t, piece);
        for (const Piece& piece : pieces)
          emitPiece(t, piece, ownMarks, contacts[t], out, marks, stats,
                    [&](const Bary& w) { return addVertex(t, w); });
        --stats.trianglesAdded;  // T itself is gone
      }
      inst.firstVertex = firstVertex;
      inst.vertexCount = static_cast<std::uint32_t>(out.positions.size()) - firstVertex;
      inst.firstTriangle = firstTriangle;
      inst.triangleCount = static_cast<std::uint32_t>(out.triangles.size()) - firstTriangle;
      out.instances.push_back(inst);
    }
    for (std::uint8_t m : marks) stats.contactEdges += (m & 1) + ((m >> 1) & 1) + ((m >> 2) & 1);
    adopt(std::move(out), std::move(marks), anyNew);
    if (stats.trianglesCut == 0 && stats.verticesAdded == 0) stats.trianglesAdded = 0;
  }

  // Room in `out` for as many vertices and triangles as `s` has (the cuts add a few).
  static void reserveLike(Scene& out, const Scene& s, bool hasUv1) {
    out.positions.reserve(s.positions.size());
    out.normals.reserve(s.positions.size());
    out.texcoords0.reserve(s.positions.size());
    if (hasUv1) out.texcoords1.reserve(s.positions.size());
    out.sourceVertex.reserve(s.positions.size());
    out.vertexBlend.reserve(s.positions.size());
    out.triangles.reserve(s.triangles.size());
    out.triangleMaterial.reserve(s.triangles.size());
    out.triangleSurface.reserve(s.triangles.size());
    out.triangleInstance.reserve(s.triangles.size());
    out.triangleDegenerate.reserve(s.triangles.size());
  }

  // A piece of triangle t as a fan of triangles (a centre vertex where the outline needs one),
  // each side along a contact marked; `addVertex` gives the vertex at barycentric weights.
  template <typename AddVertex>
  void emitPiece(std::uint32_t t, const Piece& piece, std::uint8_t ownMarks,
                 const Contacts& contacts, Scene& out, std::vector<std::uint8_t>& marks,
                 ContactCuts& stats, AddVertex&& addVertex) const {
    if (piece.size() < 3) return;
    const Frame f = frameOf(t);
    std::vector<glm::dvec2> outline;
    std::vector<std::uint32_t> ids;
    for (const Bary& b : piece) {
      outline.push_back(f.at(b));
      ids.push_back(addVertex(b));
    }
    Bary centre(0.0);
    for (const Bary& b : piece) centre += b / static_cast<double>(piece.size());
    for (const auto& tri : fan(outline)) {
      glm::uvec3 v;
      std::uint8_t m = 0;
      for (int k = 0; k < 3; ++k) v[k] = tri[k] < 0 ? addVertex(centre) : ids[tri[k]];
      for (int k = 0; k < 3; ++k) {
        const int i = tri[k], j = tri[(k + 1) % 3];
        const int count = static_cast<int>(piece.size());
        if (i < 0 || j < 0 || (i + 1) % count != j) continue;  // a spoke of the fan
        if (sideIsContact(f, piece[i], piece[j], ownMarks, contacts.cuts)) m |= 1u << k;
      }
      const glm::dvec3 a(out.positions[v.x]), b(out.positions[v.y]), c(out.positions[v.z]);
      emit(out, scene_, t, v, degenerateTriangle(a, b, c));
      marks.push_back(m);
      ++stats.trianglesAdded;
    }
  }

  // The rebuilt arrays take the place of the scene's; vertex blends only where a vertex is new,
  // contact marks only where an edge has one.
  void adopt(Scene out, std::vector<std::uint8_t> marks, bool anyNew) {
    Scene& s = scene_;
    s.positions = std::move(out.positions);
    s.normals = std::move(out.normals);
    s.texcoords0 = std::move(out.texcoords0);
    s.texcoords1 = std::move(out.texcoords1);
    s.sourceVertex = std::move(out.sourceVertex);
    s.vertexBlend = anyNew ? std::move(out.vertexBlend) : std::vector<Scene::VertexBlend>{};
    s.triangles = std::move(out.triangles);
    s.triangleMaterial = std::move(out.triangleMaterial);
    s.triangleSurface = std::move(out.triangleSurface);
    s.triangleInstance = std::move(out.triangleInstance);
    s.triangleDegenerate = std::move(out.triangleDegenerate);
    const bool anyMark = std::any_of(marks.begin(), marks.end(), [](std::uint8_t m) { return m; });
    s.triangleContactEdges = anyMark ? std::move(marks) : std::vector<std::uint8_t>{};
    s.instances = std::move(out.instances);
  }

  // A piece's side from a to b is a contact when it lies along one of T's marked edges or along
  // a cut's segment (overlapping it by more than the tolerance).
  bool sideIsContact(const Frame& f, const Bary& a, const Bary& b, std::uint8_t ownMarks,
                     const std::vector<Segment>& cuts) const {
    for (int e = 0; e < 3; ++e)
      if (a[(e + 2) % 3] == 0.0 && b[(e + 2) % 3] == 0.0) return (ownMarks >> e) & 1;
    const glm::dvec2 p = f.at(a), q = f.at(b);
    for (const Segment& cut : cuts) {
      const glm::dvec2 d = cut.b - cut.a;
      const double len = glm::length(d);
      if (std::abs(cross2(d, p - cut.a)) / len > eps_ ||
          std::abs(cross2(d, q - cut.a)) / len > eps_)
        continue;
      const double u0 = glm::dot(p - cut.a, d) / len, u1 = glm::dot(q - cut.a, d) / len;
      if (std::min(std::max(u0, u1), len) - std::max(std::min(u0, u1), 0.0) > eps_) return true;
    }
    return false;
  }

  template <typename BlendOf>
  void appendBlended(Scene& out, std::uint32_t t, const Bary& w, const glm::vec3& position,
                     bool hasUv1, BlendOf blendOf) const {
    const glm::uvec3 tri = scene_.triangles[t];
    glm::dvec3 normal(0.0);
    glm::dvec2 uv0(0.0), uv1(0.0);
    // (-weight, source vertex), each source once: at most three per corner.
    std::array<std::pair<double, std::uint32_t>, 9> ranked;
    std::size_t count = 0;
    for (int k = 0; k < 3; ++k) {
      normal += w[k] * glm::dvec3(scene_.normals[tri[k]]);
      uv0 += w[k] * glm::dvec2(scene_.texcoords0[tri[k]]);
      if (hasUv1) uv1 += w[k] * glm::dvec2(scene_.texcoords1[tri[k]]);
      const Scene::VertexBlend b = blendOf(tri[k]);
      for (int j = 0; j < 3; ++j) {
        if (b.weight[j] == 0.0f) continue;
        std::size_t i = 0;
        while (i < count && ranked[i].second != b.source[j]) ++i;
        if (i == count) ranked[count++] = {0.0, b.source[j]};
        ranked[i].first += w[k] * b.weight[j];
      }
    }
    for (std::size_t i = 0; i < count; ++i) ranked[i].first = -ranked[i].first;
    // The three heaviest sources (a vertex made from made vertices could name more).
    std::sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(count));
    Scene::VertexBlend blend;
    double total = 0.0;
    for (std::size_t j = 0; j < 3 && j < count; ++j) total -= ranked[j].first;
    for (std::size_t j = 0; j < 3; ++j) {
      blend.source[j] = j < count ? ranked[j].second : ranked[0].second;
      blend.weight[j] = j < count ? static_cast<float>(-ranked[j].first / total) : 0.0f;
    }
    const double len = glm::length(normal);
    out.positions.push_back(position);
    out.normals.push_back(len > 0 ? glm::vec3(normal / len) : glm::vec3(normals_[t]));
    out.texcoords0.push_back(glm::vec2(uv0));
    if (hasUv1) out.texcoords1.push_back(glm::vec2(uv1));
    out.sourceVertex.push_back(blend.source[0]);
    out.vertexBlend.push_back(blend);
  }

  static void emit(Scene& out, const Scene& s, std::uint32_t t, const glm::uvec3& v,
                   bool degenerate) {
    out.triangles.push_back(v);
    out.triangleMaterial.push_back(s.triangleMaterial[t]);
    out.triangleSurface.push_back(s.triangleSurface[t]);
    out.triangleInstance.push_back(s.triangleInstance[t]);
    out.triangleDegenerate.push_back(degenerate ? 1 : 0);
  }

  Scene& scene_;
  Adjacency adjacency_;
  double eps_ = kTouchMetres;
  std::vector<glm::dvec3> normals_;  // per triangle: its frame's n
  std::vector<double> minLength_;    // per receiver: a contact's least length, metres
  std::vector<Box> boxes_;
  glm::dvec3 gridLo_{0.0};
  double cell_ = 1.0;
  glm::ivec3 dims_{1};
  std::vector<std::uint32_t> large_;  // tested against every receiver
  std::vector<Node> nodes_;           // the tree over the rest (buildTree), root first
  std::vector<std::uint32_t> order_;  // the rest, each leaf's a range
  std::vector<Entry> entries_;        // their entries, in that order
  struct Item {
    glm::dvec3 centre;  // twice the box's centre
    std::uint32_t triangle;
  };
  std::vector<Item> items_;  // buildTree's scratch
  std::vector<std::vector<Piece>> pieces_;
  std::unordered_map<PositionPairKey, std::vector<double>, PositionPairHash> edgePoints_;
  std::vector<std::uint8_t> edgesWithPoints_;  // per triangle, bit e: edge e holds merged points
};

}  // namespace

ContactCuts cutAtContacts(Scene& scene, const UnwrapOptions& options) {
  LB_CHECK(scene.triangleDegenerate.size() == scene.triangles.size())
      << "cutAtContacts: a scene as the loaders finish it";
  if (!(options.texelsPerUnit > 0.0f) || !std::isfinite(options.texelsPerUnit))
    throw OptionsError("UnwrapOptions::texelsPerUnit", "must be a positive number");
  ContactCuts cuts = ContactCutter(scene, options.texelsPerUnit).run();
  const HiddenPieces hidden = hideEnclosedPieces(scene);
  cuts.hiddenPieces = hidden.pieces;
  cuts.hiddenTriangles = hidden.triangles;
  cuts.hiddenArea = hidden.area;
  return cuts;
}

}  // namespace lightbake

// Hidden pieces: after contact cuts, the piece of a floor under a box (or of a slab inside a
// pillar) is bounded by contact edges all round and lies inside solid geometry, where neither an
// eye nor light can reach it. Such a piece gets no chart and no texels (Scene::triangleHidden).
//
// A piece is a connected set of triangles of one instance (across edges that are neither borders
// nor contacts: geometry/adjacency.h). It is a candidate when a contact edge borders it (most are
// closed by contacts all round; where a wall stands at a floor's edge the footprint reaches the
// floor's outline). What is left is then tried face by face (flat faces: a table leg's top
// against the table's underside lies inside the table, though the rest of the leg does not).
// A candidate is hidden when, from sample points all over it (each triangle's centroid and points
// near its corners), every ray (along its normal and four directions tilted from it) first meets
// the back face of an opaque triangle that is single-sided or belongs to a closed shell (the
// inside of a solid, or the void behind a level's walls), or meets within a millimetre an opaque
// surface that lies against the candidate and faces it (a box's bottom on a floor: it could only
// be seen through the floor from behind, from under the level). An open tube
// standing on a floor leaves the floor inside it visible (the ray up its axis leaves through the
// top), and so does anything under an alpha-masked surface, or under a double-sided one that does
// not close round a volume: their backs are no solid's inside. Sampling, not proof: a visible
// sliver between sample points could go unseen.
#include "unwrap/hidden_pieces.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <tuple>
#include <vector>

#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <lightbake/error.h>

#include "core/math.h"
#include "geometry/adjacency.h"
#include "geometry/scene_triangle.h"

namespace lightbake {
namespace {

// Hits nearer than this (a fraction of the scene's diagonal, at least 1 mm) are the surface the
// ray starts on or one lying on it within the contact tolerance (a box's bottom face on the
// floor), not what encloses the piece.
constexpr double kNearFraction = 1e-5;
constexpr double kNearMetres = 1e-3;
// Hits within this distance of the nearest tie with it.
constexpr double kTieFraction = 1e-7;
// A piece of more triangles than this is not sampled (and stays visible): what lies hidden under
// a box or inside a wall is a few cut pieces.
constexpr std::size_t kMaxTrianglesSampled = 256;
// Sample points inset from a triangle's corners lie this far from its centroid towards them.
constexpr double kInset = 0.8;
// Flat faces: neighbours whose normals lie within this angle of the face's first triangle's
// (UnwrapOptions::planarConeDegrees' default).
constexpr double kFaceConeDegrees = 3.0;
// The tilted rays lean this far from the normal (tan of about 40 degrees).
constexpr double kTilt = 0.85;

// What the filter needs of an Embree primitive, gathered once: its Scene triangle, its unit
// normal (triangleNormal) and its material's flags.
struct Primitive {
  glm::dvec3 normal{0.0};
  std::uint32_t triangle = 0;
  bool opaque = false;
  bool doubleSided = false;
  bool closed = false;  // closedShells
};

// How a trace collects its hits.
enum class Collect : std::uint8_t {
  // Keep hits beyond near: Embree then only looks nearer than the last one kept.
  Closest,
  // Every hit up to tfar, in Embree's order, through the tie rule below.
  Ties,
  // Every hit up to tfar, each one's distance and side: the caller checks they all tie.
  Spread,
};

// Every hit along a ray, kept (the filter rejects each so that traversal goes on) as the nearest
// distance and whether a hit tied with it is a solid's back face: the ray leaves a solid there,
// whatever lies on the solid's face (a pillar's top against the ceiling shows the ceiling's
// front at the same distance).
struct HitCollector {
  RTCIntersectContext context;            // first: Embree hands the filter a pointer to it
  const Primitive* primitives = nullptr;  // per Embree primitive
  const std::vector<std::int32_t>* candidateOf = nullptr;  // per Scene triangle, or -1
  std::int32_t self = -1;                                  // the candidate the ray starts on
  glm::dvec3 direction{0.0};
  double near = 0.0, tie = 0.0;
  double nearest = std::numeric_limits<double>::infinity();
  double farthest = -std::numeric_limits<double>::infinity();  // Spread: the farthest hit
  bool nearestSolidBack = false;  // Closest: a hit kept at `nearest` is a solid's back
  bool anySolidBack = false;      // Spread
  bool covered = false;           // an opaque surface lies against the candidate, facing it
  Collect collect = Collect::Closest;
};

bool solidBack(const HitCollector& c, const Primitive& p) {
  return glm::dot(p.normal, c.direction) > 0 && p.opaque && (!p.doubleSided || p.closed);
}

void collectHit(const RTCFilterFunctionNArguments* args) {
  auto* c = reinterpret_cast<HitCollector*>(args->context);
  if (args->valid[0] == 0) return;
  const double t = RTCRayN_tfar(args->ray, args->N, 0);
  const Primitive& p = c->primitives[RTCHitN_primID(args->hit, args->N, 0)];
  args->valid[0] = 0;                                    // go on: every hit is seen
  if ((*c->candidateOf)[p.triangle] == c->self) return;  // the candidate itself
  if (t < c->near) {
    // What the candidate lies on or against: an opaque surface there that faces it (a floor
    // under a box's bottom) covers it; one turned away from it is seen through. A covered
    // candidate's ray has its answer: kept, the hit ends it (Embree looks no farther).
    if (p.opaque && (p.doubleSided || glm::dot(p.normal, c->direction) < 0)) {
      c->covered = true;
      if (c->collect == Collect::Closest) args->valid[0] = -1;
    }
    return;
  }
  const bool back = solidBack(*c, p);
  switch (c->collect) {
    case Collect::Closest:
      args->valid[0] = -1;  // kept: the ray now ends here
      if (t < c->nearest)
        c->nearestSolidBack = back;
      else if (t == c->nearest)
        c->nearestSolidBack = c->nearestSolidBack || back;
      c->nearest = std::min(c->nearest, t);
      return;
    case Collect::Ties:
      if (t < c->nearest - c->tie) {
        c->nearest = t;
        c->nearestSolidBack = back;
      } else if (t <= c->nearest + c->tie) {
        c->nearestSolidBack = c->nearestSolidBack || back;
        c->nearest = std::min(c->nearest, t);
      }
      return;
    case Collect::Spread:
      c->nearest = std::min(c->nearest, t);
      c->farthest = std::max(c->farthest, t);
      c->anySolidBack = c->anySolidBack || back;
      return;
  }
}

class HiddenFinder {
 public:
  explicit HiddenFinder(Scene& scene) : scene_(scene) {}

  HiddenPieces run() {
    HiddenPieces stats;
    const std::size_t n = scene_.triangles.size();
    scene_.triangleHidden.assign(n, 0);
    if (n == 0 || scene_.triangleContactEdges.empty()) return finish(stats);
    adjacency_ = buildAdjacency(scene_);
    closed_ = closedShells();
    buildTracer();
    // Pieces first, then the flat faces of what is left: a table leg's top against the table's
    // underside lies inside the table, though the leg around it does not.
    hideEnclosed(candidatePieces(), stats);
    hideEnclosed(flatFaces(), stats);
    return finish(stats);
  }

  ~HiddenFinder() {
    if (rtcScene_) rtcReleaseScene(rtcScene_);
    if (device_) rtcReleaseDevice(device_);
  }

 private:
  void hideEnclosed(const std::vector<std::vector<std::uint32_t>>& candidates,
                    HiddenPieces& stats) {
    candidateOf_.assign(scene_.triangles.size(), -1);
    for (std::size_t k = 0; k < candidates.size(); ++k)
      for (std::uint32_t t : candidates[k]) candidateOf_[t] = static_cast<std::int32_t>(k);
    std::vector<std::uint8_t> hidden(candidates.size(), 0);
    tbb::parallel_for(std::size_t(0), candidates.size(), [&](std::size_t k) {
      hidden[k] = enclosed(candidates[k], static_cast<std::int32_t>(k)) ? 1 : 0;
    });
    for (std::size_t k = 0; k < candidates.size(); ++k) {
      if (!hidden[k]) continue;
      ++stats.pieces;
      for (std::uint32_t t : candidates[k]) {
        scene_.triangleHidden[t] = 1;
        ++stats.triangles;
        stats.area += triangleArea(scene_, t);
      }
    }
  }

  // Flat faces of instances with a light map, not hidden yet: triangles joined across edges to
  // neighbours whose normals lie within kFaceConeDegrees of the first one's.
  std::vector<std::vector<std::uint32_t>> flatFaces() const {
    const std::size_t n = scene_.triangles.size();
    const double minCos = std::cos(kFaceConeDegrees * kPi / 180.0);
    std::vector<std::uint8_t> seen(n, 0);
    std::vector<std::vector<std::uint32_t>> faces;
    for (std::uint32_t seed = 0; seed < n; ++seed) {
      if (seen[seed] || scene_.triangleDegenerate[seed] || scene_.triangleHidden[seed]) continue;
      if (!scene_.instances[scene_.triangleInstance[seed]].receiveLightmap) continue;
      const glm::dvec3 n0 = triangleNormal(scene_, seed);
      std::vector<std::uint32_t> face{seed};
      seen[seed] = 1;
      for (std::size_t head = 0; head < face.size(); ++head)
        for (int e = 0; e < 3; ++e) {
          const std::int32_t u = adjacency_.neighbour[face[head]][e];
          if (u < 0 || seen[u] || scene_.triangleHidden[u]) continue;
          if (glm::dot(triangleNormal(scene_, static_cast<std::uint32_t>(u)), n0) < minCos)
            continue;
          seen[u] = 1;
          face.push_back(static_cast<std::uint32_t>(u));
        }
      faces.push_back(std::move(face));
    }
    return faces;
  }

  HiddenPieces finish(HiddenPieces stats) {
    if (stats.pieces == 0) scene_.triangleHidden.clear();  // empty: none hidden
    return stats;
  }

  // Pieces of instances with a light map that a contact edge borders.
  std::vector<std::vector<std::uint32_t>> candidatePieces() const {
    const Adjacency& adjacency = adjacency_;
    const std::size_t n = scene_.triangles.size();
    std::vector<std::uint8_t> seen(n, 0);
    std::vector<std::vector<std::uint32_t>> pieces;
    for (std::uint32_t seed = 0; seed < n; ++seed) {
      if (seen[seed] || scene_.triangleDegenerate[seed]) continue;
      if (!scene_.instances[scene_.triangleInstance[seed]].receiveLightmap) continue;
      std::vector<std::uint32_t> piece{seed};
      seen[seed] = 1;
      bool anyContact = false;
      for (std::size_t head = 0; head < piece.size(); ++head) {
        const std::uint32_t t = piece[head];
        for (int e = 0; e < 3; ++e) {
          const std::int32_t u = adjacency.neighbour[t][e];
          if (u < 0) {
            const bool contact = (scene_.triangleContactEdges[t] >> e) & 1;
            anyContact = anyContact || contact;
            continue;
          }
          if (seen[u]) continue;
          seen[u] = 1;
          piece.push_back(static_cast<std::uint32_t>(u));
        }
      }
      if (anyContact) pieces.push_back(std::move(piece));
    }
    return pieces;
  }

  // Per triangle: 1 when its shell (the triangles of its instance joined through edges with the
  // same end positions, cuts or not) is closed, every edge used by exactly two triangles. The
  // back of a double-sided surface is a solid's inside only when the surface closes round it.
  std::vector<std::uint8_t> closedShells() const {
    const std::size_t n = scene_.triangles.size();
    std::vector<std::uint32_t> parent(n);
    for (std::uint32_t t = 0; t < n; ++t) parent[t] = t;
    auto find = [&](std::uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    // Edges by the IDs of their end positions (equal floats, -0 as +0: one ID), smaller first.
    const std::vector<std::uint32_t> positionId = positionIds();
    // Sorted by (instance, a) in `high`, then (b, triangle) in `low`.
    struct EdgeUse {
      std::uint64_t high, low;
      std::uint32_t triangle() const { return static_cast<std::uint32_t>(low); }
    };
    auto key = [](const EdgeUse& u) { return std::make_pair(u.high, u.low >> 32); };
    std::vector<EdgeUse> uses;
    for (std::uint32_t t = 0; t < n; ++t) {
      if (scene_.triangleDegenerate[t]) continue;
      if (!scene_.materials[scene_.triangleMaterial[t]].doubleSided) continue;
      for (int e = 0; e < 3; ++e) {
        std::uint32_t a = positionId[scene_.triangles[t][e]];
        std::uint32_t b = positionId[scene_.triangles[t][(e + 1) % 3]];
        if (b < a) std::swap(a, b);
        uses.push_back(
            {(std::uint64_t{scene_.triangleInstance[t]} << 32) | a, (std::uint64_t{b} << 32) | t});
      }
    }
    tbb::parallel_sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
      return x.high < y.high || (x.high == y.high && x.low < y.low);
    });
    std::vector<std::uint8_t> open(n, 0);
    for (std::size_t k = 0; k < uses.size();) {
      std::size_t end = k + 1;
      while (end < uses.size() && key(uses[end]) == key(uses[k])) ++end;
      if (end - k != 2) open[uses[k].triangle()] = 1;
      for (std::size_t j = k + 1; j < end; ++j)
        parent[find(uses[j].triangle())] = find(uses[k].triangle());
      k = end;
    }
    std::vector<std::uint8_t> shellOpen(n, 0), closed(n, 0);
    for (std::uint32_t t = 0; t < n; ++t)
      if (open[t]) shellOpen[find(t)] = 1;
    for (const EdgeUse& u : uses) closed[u.triangle()] = shellOpen[find(u.triangle())] ? 0 : 1;
    return closed;
  }

  // Per Scene vertex of a double-sided triangle: one ID for all such vertices at exactly the
  // same position (-0 as +0).
  std::vector<std::uint32_t> positionIds() const {
    auto bits = [&](std::uint32_t v, int k) {
      const float x = scene_.positions[v][k] + 0.0f;  // -0 becomes +0
      std::uint32_t b;
      std::memcpy(&b, &x, sizeof b);
      return b;
    };
    struct Keyed {
      std::uint32_t x, y, z, vertex;
    };
    std::vector<Keyed> order;
    std::vector<std::uint8_t> used(scene_.positions.size(), 0);
    for (std::uint32_t t = 0; t < scene_.triangles.size(); ++t) {
      if (scene_.triangleDegenerate[t]) continue;
      if (!scene_.materials[scene_.triangleMaterial[t]].doubleSided) continue;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = scene_.triangles[t][k];
        if (used[v]) continue;
        used[v] = 1;
        order.push_back({bits(v, 0), bits(v, 1), bits(v, 2), v});
      }
    }
    auto less = [](const Keyed& p, const Keyed& q) {
      return std::tie(p.x, p.y, p.z, p.vertex) < std::tie(q.x, q.y, q.z, q.vertex);
    };
    tbb::parallel_sort(order.begin(), order.end(), less);
    std::vector<std::uint32_t> id(scene_.positions.size(), 0);
    for (std::size_t i = 0; i < order.size(); ++i) {
      const bool same = i > 0 && order[i].x == order[i - 1].x && order[i].y == order[i - 1].y &&
                        order[i].z == order[i - 1].z;
      id[order[i].vertex] = same ? id[order[i - 1].vertex] : order[i].vertex;
    }
    return id;
  }

  void buildTracer() {
    device_ = rtcNewDevice(nullptr);
    if (!device_)
      throw Error("Embree: cannot create a device for finding hidden pieces (error " +
                  std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
    rtcScene_ = rtcNewScene(device_);
    rtcSetSceneFlags(rtcScene_, RTC_SCENE_FLAG_ROBUST);
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    for (std::uint32_t t = 0; t < scene_.triangles.size(); ++t) {
      if (scene_.triangleDegenerate[t] || scene_.instances[scene_.triangleInstance[t]].backOf >= 0)
        continue;
      triangleOf_.push_back(t);
      for (int k = 0; k < 3; ++k) {
        lo = glm::min(lo, triangleCorner(scene_, t, k));
        hi = glm::max(hi, triangleCorner(scene_, t, k));
      }
    }
    primitives_.resize(triangleOf_.size());
    tbb::parallel_for(std::size_t(0), triangleOf_.size(), [&](std::size_t i) {
      const std::uint32_t t = triangleOf_[i];
      const Material& m = scene_.materials[scene_.triangleMaterial[t]];
      primitives_[i] = {triangleNormal(scene_, t), t, m.alphaMode == AlphaMode::Opaque,
                        m.doubleSided, closed_[t] != 0};
    });
    const double diagonal = triangleOf_.empty() ? 0.0 : glm::length(hi - lo);
    near_ = std::max(kNearMetres, kNearFraction * diagonal);
    tie_ = kTieFraction * std::max(diagonal, 1.0);
    if (!triangleOf_.empty()) {
      RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0,
                                                            RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                            scene_.positions.size()));
      for (std::size_t i = 0; i < scene_.positions.size(); ++i)
        for (int k = 0; k < 3; ++k) v[3 * i + k] = scene_.positions[i][k];
      auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
          g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), triangleOf_.size()));
      for (std::size_t i = 0; i < triangleOf_.size(); ++i)
        for (int k = 0; k < 3; ++k) idx[3 * i + k] = scene_.triangles[triangleOf_[i]][k];
      rtcSetGeometryIntersectFilterFunction(g, &collectHit);
      rtcCommitGeometry(g);
      rtcAttachGeometry(rtcScene_, g);
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(rtcScene_);
  }

  // Does the ray from `origin` (on candidate `self`) along `direction` meet an opaque surface
  // lying against the candidate, or else show a solid's inside first? A closest-hit query finds
  // the nearest hit beyond near_ (and sees every hit nearer than near_); then every hit up to it
  // and those tied with it are collected: nothing farther can change the answer, and collecting
  // all hits along the whole ray (through every building of a city) cost most of the time.
  //
  // The tie rule (Collect::Ties) always keeps the nearest hits' sides, so a solid's back kept
  // there answers at once. Otherwise the hits from the nearest on are gathered first (a short
  // span of the ray, cheap to traverse): when they lie within half a tie of the nearest, the
  // rule joins them all in any order and their sides answer; only hits spread wider are
  // collected again from the ray's start, in Embree's order, as the rule reads them.
  bool meetsSolidBack(const glm::dvec3& origin, const glm::dvec3& direction,
                      std::int32_t self) const {
    const HitCollector first = trace(origin, direction, self, 0.0f,
                                     std::numeric_limits<float>::infinity(), Collect::Closest);
    if (first.covered) return true;
    if (!std::isfinite(first.nearest)) return false;  // nothing beyond: the ray leaves
    if (first.nearestSolidBack) return true;
    const float reach = std::nextafter(static_cast<float>(first.nearest + 2.0 * tie_), INFINITY);
    const float from =
        std::nextafter(std::nextafter(static_cast<float>(first.nearest), 0.0f), 0.0f);
    const HitCollector spread = trace(origin, direction, self, from, reach, Collect::Spread);
    if (spread.nearest == first.nearest && spread.farthest <= first.nearest + 0.5 * tie_)
      return spread.anySolidBack;
    const HitCollector c = trace(origin, direction, self, 0.0f, reach, Collect::Ties);
    return c.covered || c.nearestSolidBack;
  }

  // The hits along the ray from `tnear` to `tfar`, collected as `collect` says (Closest: only
  // the nearest beyond near_, and every one nearer than near_).
  HitCollector trace(const glm::dvec3& origin, const glm::dvec3& direction, std::int32_t self,
                     float tnear, float tfar, Collect collect) const {
    HitCollector c;
    c.collect = collect;
    rtcInitIntersectContext(&c.context);
    c.primitives = primitives_.data();
    c.candidateOf = &candidateOf_;
    c.self = self;
    c.direction = direction;
    c.near = near_;
    c.tie = tie_;
    RTCRayHit rh{};
    rh.ray.org_x = static_cast<float>(origin.x);
    rh.ray.org_y = static_cast<float>(origin.y);
    rh.ray.org_z = static_cast<float>(origin.z);
    rh.ray.dir_x = static_cast<float>(direction.x);
    rh.ray.dir_y = static_cast<float>(direction.y);
    rh.ray.dir_z = static_cast<float>(direction.z);
    rh.ray.tnear = tnear;
    rh.ray.tfar = tfar;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(rtcScene_, &c.context, &rh);
    return c;
  }

  // Every ray from every sample point meets a solid's inside first. Every triangle is sampled,
  // at its centroid and at points inset from its corners, so that no corner of the piece that
  // reaches out of the solid goes unseen; a piece too large to sample so is left visible.
  bool enclosed(const std::vector<std::uint32_t>& piece, std::int32_t self) const {
    if (piece.size() > kMaxTrianglesSampled) return false;
    // The largest first: a visible piece is usually found out at once.
    std::vector<std::pair<double, std::uint32_t>> order;
    order.reserve(piece.size());
    for (std::uint32_t t : piece) order.emplace_back(triangleArea(scene_, t), t);
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    for (const auto& [area, t] : order) {
      const glm::dvec3 n = triangleNormal(scene_, t);
      if (glm::dot(n, n) == 0) continue;
      const glm::dvec3 c[3] = {triangleCorner(scene_, t, 0), triangleCorner(scene_, t, 1),
                               triangleCorner(scene_, t, 2)};
      const glm::dvec3 centroid = (c[0] + c[1] + c[2]) / 3.0;
      const glm::dvec3 a = std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
      const glm::dvec3 u = glm::normalize(glm::cross(a, n)), v = glm::cross(n, u);
      const glm::dvec3 directions[5] = {n, n + kTilt * u, n - kTilt * u, n + kTilt * v,
                                        n - kTilt * v};
      const glm::dvec3 points[4] = {centroid, glm::mix(centroid, c[0], kInset),
                                    glm::mix(centroid, c[1], kInset),
                                    glm::mix(centroid, c[2], kInset)};
      for (const glm::dvec3& origin : points)
        for (const glm::dvec3& d : directions)
          if (!meetsSolidBack(origin, glm::normalize(d), self)) return false;
    }
    return true;
  }

  Scene& scene_;
  RTCDevice device_ = nullptr;
  RTCScene rtcScene_ = nullptr;
  std::vector<std::uint32_t> triangleOf_;  // Embree primitive -> Scene triangle
  std::vector<Primitive> primitives_;      // per Embree primitive
  std::vector<std::uint8_t> closed_;       // closedShells
  Adjacency adjacency_;
  std::vector<std::int32_t> candidateOf_;  // per triangle: the candidate being tried, or -1
  double near_ = kNearMetres, tie_ = 0.0;
};

}  // namespace

HiddenPieces hideEnclosedPieces(Scene& scene) {
  return HiddenFinder(scene).run();
}

}  // namespace lightbake

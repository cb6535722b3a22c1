// Chart merging: after the charts of a scene are grown (planar groups, curved regions split by
// bisection), neighbouring charts are joined wherever an LSCM (Levy et al. 2002) of their union
// keeps the bounds every curved chart keeps (UnwrapOptions::maxStretch, maxDensityDeviation, no
// fold, no overlap): a small planar group beside a curved region, the cut pieces of a plank, the
// halves that bisection left. Charts are only joined across edges whose faces turn by less than
// half the curved cone (UnwrapOptions::curvedConeDegrees): a crease (a box's edge) stays a chart
// border, as the planar groups have it. The union's normals may spread wider than the cone that
// curved regions grow in: the LSCM's bounds are what a chart must keep.
//
// A union is first solved with the larger chart held where it is but for a ring of vertices
// round the seam, which move with the smaller chart's (an LSCM the size of the smaller chart);
// the whole union is scaled to its area. Where that fails the density bounds (a large chart
// whose conformal scale a whole solve would spread), or the larger chart cannot be held, the
// whole union is solved. A chart's per-triangle metrics are kept, so that a union measures
// and tests for overlap only the triangles that moved.
//
// Rounds: the pairs of neighbouring charts, by the edges they share (most first; ties: lower
// indices), one merge per chart a round; each round's unions are parameterized in parallel and
// applied in that order, so the result does not depend on the thread count. A pair whose union
// failed is not tried again, though one of its charts grow later.
#include "unwrap/chart_merge.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>
#include <tuple>
#include <vector>

#include <tbb/parallel_for.h>

#include "core/math.h"
#include "geometry/distortion.h"
#include "geometry/scene_triangle.h"
#include "unwrap/lscm.h"

namespace lightbake {
namespace {

// Rounds of merging (each joins every chart at most once).
constexpr int kRounds = 32;
// A merged chart's triangles stretch by at most this much (or as much as one of its two charts'
// did): LSCM keeps the mean within maxStretch but may leave a sliver far beyond.
constexpr double kMaxTriangleStretch = 2.0;
// A union may go beyond the bounds every curved chart keeps (UnwrapOptions::maxDensityDeviation,
// and maxStretch's excess over 1) by this factor, as long as the scene's charts together stay
// within kSceneDeviation (area-weighted RMS density deviation) and kSceneStretch (mean stretch):
// a margin under the bounds the atlas promises (density CV 0.02, mean stretch 1.05).
constexpr double kRelaxed = 2.0;
constexpr double kSceneDeviation = 0.015;
constexpr double kSceneStretch = 1.04;
// A union of more triangles than this is not tried: its LSCM costs the most and rarely passes.
constexpr std::size_t kMaxUnionTriangles = 512;
// Rings of the larger chart's vertices round the seam that move when a smaller chart joins it
// (the ship, a whole solve after every failure: 1 ring 5,640 charts, 2 rings 5,637 for more
// solving; held solves alone: 5,754 and 5,778).
constexpr int kRelaxRings = 1;

// Two UV triangles overlap when no edge normal of either separates their interiors (shared edges
// and corners do not count), as unwrap's own overlap test has it.
bool trianglesOverlap(const glm::dvec2* p, const glm::dvec2* q) {
  const double scale = std::max(glm::length(p[1] - p[0]), glm::length(q[1] - q[0]));
  const double eps = 1e-6 * scale;
  for (int tri = 0; tri < 2; ++tri) {
    const glm::dvec2* s = tri == 0 ? p : q;
    for (int e = 0; e < 3; ++e) {
      const glm::dvec2 d = s[(e + 1) % 3] - s[e];
      const glm::dvec2 axis(-d.y, d.x);
      const double len = glm::length(axis);
      if (len == 0) continue;
      double minP = INFINITY, maxP = -INFINITY, minQ = INFINITY, maxQ = -INFINITY;
      for (int k = 0; k < 3; ++k) {
        const double vp = glm::dot(axis, p[k]), vq = glm::dot(axis, q[k]);
        minP = std::min(minP, vp);
        maxP = std::max(maxP, vp);
        minQ = std::min(minQ, vq);
        maxQ = std::max(maxQ, vq);
      }
      if (std::min(maxP, maxQ) - std::max(minP, minQ) <= eps * len) return false;  // separated
    }
  }
  return true;
}

// Does any of the moved triangles (UVs at 3i..3i+2; all when `moved` is empty) overlap another
// triangle? Those not moved are known not to overlap each other. A uniform grid over the moved
// triangles' bounds, laid out flat (counts, then offsets): each pair that shares a cell is
// tested once; triangles not moved and outside those bounds are not looked at.
bool anyOverlap(const std::vector<glm::dvec2>& uv, const std::vector<std::uint8_t>& moved) {
  const std::size_t n = uv.size() / 3;
  auto isMoved = [&](std::size_t i) { return moved.empty() || moved[i]; };
  glm::dvec2 lo(INFINITY), hi(-INFINITY);
  std::size_t movedCount = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!isMoved(i)) continue;
    ++movedCount;
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, uv[3 * i + k]);
      hi = glm::max(hi, uv[3 * i + k]);
    }
  }
  if (movedCount == 0) return false;
  // Scratch kept per thread: most unions are a few triangles, tried by the thousand.
  struct Scratch {
    std::vector<std::uint32_t> inPlay, start, fill, members, stamp;
    std::vector<glm::ivec4> range;
    std::vector<glm::dvec4> box;
  };
  static thread_local Scratch scratch;
  // The triangles in play: the moved ones, then those held that reach their bounds.
  std::vector<std::uint32_t>& inPlay = scratch.inPlay;
  inPlay.clear();
  for (std::uint32_t i = 0; i < n; ++i)
    if (isMoved(i)) inPlay.push_back(i);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (isMoved(i)) continue;
    const glm::dvec2* q = &uv[3 * i];
    const glm::dvec2 a = glm::min(q[0], glm::min(q[1], q[2])),
                     b = glm::max(q[0], glm::max(q[1], q[2]));
    if (a.x <= hi.x && a.y <= hi.y && b.x >= lo.x && b.y >= lo.y) inPlay.push_back(i);
  }
  const std::size_t m = inPlay.size();
  std::vector<glm::dvec4>& box = scratch.box;  // x0, y0, x1, y1
  box.resize(m);
  for (std::size_t j = 0; j < m; ++j) {
    const glm::dvec2* q = &uv[3 * inPlay[j]];
    const glm::dvec2 a = glm::min(q[0], glm::min(q[1], q[2])),
                     b = glm::max(q[0], glm::max(q[1], q[2]));
    box[j] = {a.x, a.y, b.x, b.y};
  }
  // Bounds apart (touching counts as apart) cannot overlap.
  auto test = [&](std::size_t j, std::size_t k) {
    const glm::dvec4 &p = box[j], &q = box[k];
    if (p.z <= q.x || q.z <= p.x || p.w <= q.y || q.w <= p.y) return false;
    return trianglesOverlap(&uv[3 * inPlay[j]], &uv[3 * inPlay[k]]);
  };
  // A few triangles: each moved one against all the others, cheaper than a grid.
  constexpr std::size_t kAllPairs = 65536;
  if (movedCount * m <= kAllPairs) {
    for (std::size_t j = 0; j < movedCount; ++j)
      for (std::size_t k = j + 1; k < m; ++k)
        if (test(j, k)) return true;
    return false;
  }
  const glm::dvec2 extent = glm::max(hi - lo, glm::dvec2(1e-12));
  const double cell =
      std::max(std::sqrt(extent.x * extent.y / (0.5 * m)), std::max(extent.x, extent.y) / 1024.0);
  const int nx = std::max(1, std::min(1024, static_cast<int>(std::ceil(extent.x / cell))));
  const int ny = std::max(1, std::min(1024, static_cast<int>(std::ceil(extent.y / cell))));
  std::vector<glm::ivec4>& range = scratch.range;  // x0, x1, y0, y1
  range.resize(m);
  // Clamped before the conversion: a held triangle far beyond the moved ones' extent would
  // overflow an int.
  auto cellOf = [cell](double offset, int cells) {
    return static_cast<int>(std::clamp(offset / cell, 0.0, static_cast<double>(cells - 1)));
  };
  for (std::size_t j = 0; j < m; ++j)
    range[j] = {cellOf(box[j].x - lo.x, nx), cellOf(box[j].z - lo.x, nx),
                cellOf(box[j].y - lo.y, ny), cellOf(box[j].w - lo.y, ny)};
  auto forCells = [&](std::size_t j, auto&& f) {
    for (int y = range[j].z; y <= range[j].w; ++y)
      for (int x = range[j].x; x <= range[j].y; ++x) f(static_cast<std::size_t>(y) * nx + x);
  };
  std::vector<std::uint32_t>& start = scratch.start;
  start.assign(static_cast<std::size_t>(nx) * ny + 1, 0);
  for (std::size_t j = 0; j < m; ++j) forCells(j, [&](std::size_t c) { ++start[c + 1]; });
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<std::uint32_t>&fill = scratch.fill, &members = scratch.members,
  &stamp = scratch.stamp;
  fill.assign(start.begin(), start.end() - 1);
  members.resize(start.back());
  stamp.assign(m, UINT32_MAX);
  // Held triangles first, untested; then each moved one against all before it.
  for (std::size_t j = movedCount; j < m; ++j)
    forCells(j, [&](std::size_t c) { members[fill[c]++] = static_cast<std::uint32_t>(j); });
  for (std::uint32_t j = 0; j < movedCount; ++j) {
    bool overlap = false;
    forCells(j, [&](std::size_t c) {
      for (std::uint32_t k = start[c]; k < fill[c] && !overlap; ++k) {
        const std::uint32_t other = members[k];
        if (stamp[other] == j) continue;
        stamp[other] = j;
        overlap = test(j, other);
      }
      members[fill[c]++] = j;
    });
    if (overlap) return true;
  }
  return false;
}

// A chart's distortion, area-weighted sums over its triangles: area, squared density deviation
// from the target, stretch.
struct Distortions {
  double area = 0.0, deviationSq = 0.0, stretch = 0.0;
};

// One triangle of a chart: its 3D area, its density over the target, its stretch.
struct TriangleMetric {
  double area = 0.0, ratio = 1.0, stretch = 1.0;
};

// A chart's per-triangle metrics (in its triangles' order), their sums, the most any of its
// triangles stretches, and whether any folds (a chart unwrap made that way: never held).
struct ChartMetrics {
  std::vector<TriangleMetric> triangles;
  Distortions sums;
  double worstStretch = 0.0;
  bool folds = false;
};

// A union being judged: UVs (texels, 3 per triangle: the first chart's, then the second's), per
// triangle whether it was solved (moved) or held where the larger chart had it, and the metrics
// (held ones: the larger chart's).
struct Draft {
  std::vector<glm::dvec2> uv;
  std::vector<std::uint8_t> moved;  // empty: all moved
  std::vector<TriangleMetric> metric;
};

// Why a union failed, or how it passed.
enum class Verdict { kFails, kFailsDensity, kRelaxed, kStrict };

// A union that passed (or not: verdict): the chart and its metrics.
struct Union {
  Chart chart;
  ChartMetrics metrics;
  Verdict verdict = Verdict::kFails;
};

class Merger {
 public:
  Merger(const Scene& scene, const Adjacency& adjacency, const UnwrapOptions& options,
         Charts& charts)
      : scene_(scene), adjacency_(adjacency), options_(options), charts_(charts) {}

  void run() {
    std::vector<Chart>& cs = charts_.charts;
    alive_.assign(cs.size(), 1);
    metrics_.resize(cs.size());
    indexCorners();
    linkNeighbours();
    for (std::size_t c = 0; c < cs.size(); ++c) {
      metrics_[c] = measure(cs[c]);
      total_.area += metrics_[c].sums.area;
      total_.deviationSq += metrics_[c].sums.deviationSq;
      total_.stretch += metrics_[c].sums.stretch;
    }
    for (int round = 0; round < kRounds; ++round)
      if (!mergeRound()) break;
    std::vector<Chart> kept;
    for (std::size_t c = 0; c < cs.size(); ++c)
      if (alive_[c]) kept.push_back(std::move(cs[c]));
    cs = std::move(kept);
    std::fill(charts_.chartOfTriangle.begin(), charts_.chartOfTriangle.end(), -1);
    for (std::size_t c = 0; c < cs.size(); ++c)
      for (std::uint32_t t : cs[c].triangles)
        charts_.chartOfTriangle[t] = static_cast<std::int32_t>(c);
  }

 private:
  struct Pair {
    std::uint32_t a, b;
    int shared;
  };

  // What charts c and d share: the edges between them, and whether one of them is a crease.
  struct Link {
    int shared = 0;
    bool crease = false;
  };

  // Each charted triangle's corner keys (its welded vertices, or a sliver whose short edge
  // welded shut: its own, after all welded ones), its place in its chart, and per key the
  // triangles that use it.
  void indexCorners() {
    const std::vector<Chart>& cs = charts_.charts;
    const std::size_t keys = 2 * scene_.positions.size();
    keys_.assign(scene_.triangles.size(), {0, 0, 0});
    slot_.assign(scene_.triangles.size(), 0);
    keyStart_.assign(keys + 1, 0);
    for (const Chart& chart : cs)
      for (std::size_t i = 0; i < chart.triangles.size(); ++i) {
        const std::uint32_t t = chart.triangles[i];
        const glm::uvec3& v = scene_.triangles[t];
        std::array<std::uint32_t, 3> key;
        for (int k = 0; k < 3; ++k) key[k] = adjacency_.weldedVertex[v[k]];
        if (key[0] == key[1] || key[1] == key[2] || key[0] == key[2])
          for (int k = 0; k < 3; ++k)
            key[k] = static_cast<std::uint32_t>(scene_.positions.size() + v[k]);
        keys_[t] = key;
        slot_[t] = static_cast<std::uint32_t>(i);
        for (int k = 0; k < 3; ++k) ++keyStart_[key[k] + 1];
      }
    for (std::size_t k = 0; k < keys; ++k) keyStart_[k + 1] += keyStart_[k];
    keyTriangles_.resize(keyStart_.back());
    std::vector<std::uint32_t> fill(keyStart_.begin(), keyStart_.end() - 1);
    for (const Chart& chart : cs)
      for (std::uint32_t t : chart.triangles)
        for (int k = 0; k < 3; ++k) keyTriangles_[fill[keys_[t][k]]++] = t;
  }

  // The links between neighbouring charts, each edge counted once (from the chart of the lower
  // index), kept both ways.
  void linkNeighbours() {
    const std::vector<Chart>& cs = charts_.charts;
    // A crease as the planar groups have it: a turn beyond half the curved cone.
    const double minCos = std::cos(0.5 * options_.curvedConeDegrees * kPi / 180.0);
    links_.assign(cs.size(), {});
    for (std::uint32_t c = 0; c < cs.size(); ++c)
      for (std::uint32_t t : cs[c].triangles)
        for (int e = 0; e < 3; ++e) {
          const std::int32_t u = adjacency_.neighbour[t][e];
          if (u < 0) continue;
          const std::int32_t d = charts_.chartOfTriangle[static_cast<std::size_t>(u)];
          if (d <= static_cast<std::int32_t>(c)) continue;
          Link& link = links_[c][static_cast<std::uint32_t>(d)];
          ++link.shared;
          if (glm::dot(triangleNormal(scene_, t),
                       triangleNormal(scene_, static_cast<std::uint32_t>(u))) < minCos)
            link.crease = true;
        }
    for (std::uint32_t c = 0; c < cs.size(); ++c)
      for (const auto& [d, link] : links_[c])
        if (d > c) links_[d][c] = link;
  }

  // Chart b joined chart a: b's links become a's.
  void moveLinks(std::uint32_t a, std::uint32_t b) {
    for (const auto& [d, link] : links_[b]) {
      links_[d].erase(b);
      if (d == a) continue;
      Link& mine = links_[a][d];
      mine.shared += link.shared;
      mine.crease = mine.crease || link.crease;
      links_[d][a] = mine;
    }
    links_[b].clear();
  }

  // The pairs to try this round: neighbours across gentle edges, not known to fail, each chart
  // in one pair at most.
  std::vector<Pair> pairsToTry() const {
    const std::vector<Chart>& cs = charts_.charts;
    std::vector<Pair> pairs;
    for (std::uint32_t a = 0; a < cs.size(); ++a) {
      if (!alive_[a]) continue;
      for (auto it = links_[a].upper_bound(a); it != links_[a].end(); ++it) {
        const std::uint32_t b = it->first;
        if (it->second.crease) continue;
        if (cs[a].triangles.size() + cs[b].triangles.size() > kMaxUnionTriangles) continue;
        if (failed_.count({a, b})) continue;
        pairs.push_back({a, b, it->second.shared});
      }
    }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) {
      return std::tie(y.shared, x.a, x.b) < std::tie(x.shared, y.a, y.b);
    });
    std::vector<std::uint8_t> used(cs.size(), 0);
    std::vector<Pair> chosen;
    for (const Pair& p : pairs) {
      if (used[p.a] || used[p.b]) continue;
      used[p.a] = used[p.b] = 1;
      chosen.push_back(p);
    }
    return chosen;
  }

  bool mergeRound() {
    const std::vector<Pair> pairs = pairsToTry();
    if (pairs.empty()) return false;
    std::vector<Union> unions(pairs.size());
    tbb::parallel_for(std::size_t(0), pairs.size(),
                      [&](std::size_t k) { tryUnion(pairs[k].a, pairs[k].b, unions[k]); });
    bool merged = false;
    std::vector<Chart>& cs = charts_.charts;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const auto [a, b, shared] = pairs[k];
      const Distortions& u = unions[k].metrics.sums;
      const Distortions &sa = metrics_[a].sums, &sb = metrics_[b].sums;
      Distortions after = total_;
      after.deviationSq += u.deviationSq - sa.deviationSq - sb.deviationSq;
      after.stretch += u.stretch - sa.stretch - sb.stretch;
      // A union within only the relaxed bounds must leave the scene within its own.
      const bool fits = after.deviationSq <= after.area * kSceneDeviation * kSceneDeviation &&
                        after.stretch <= after.area * kSceneStretch;
      const Verdict verdict = unions[k].verdict;
      if (verdict != Verdict::kStrict && (verdict != Verdict::kRelaxed || !fits)) {
        failed_.insert({a, b});
        continue;
      }
      total_.deviationSq = after.deviationSq;
      total_.stretch = after.stretch;
      metrics_[a] = std::move(unions[k].metrics);
      metrics_[b] = ChartMetrics{};
      moveLinks(a, b);
      const auto offset = static_cast<std::uint32_t>(cs[a].triangles.size());
      for (std::size_t i = 0; i < cs[b].triangles.size(); ++i) {
        const std::uint32_t t = cs[b].triangles[i];
        charts_.chartOfTriangle[t] = static_cast<std::int32_t>(a);
        slot_[t] = offset + static_cast<std::uint32_t>(i);
      }
      cs[a] = std::move(unions[k].chart);
      cs[b] = Chart{};
      alive_[b] = 0;
      merged = true;
    }
    return merged;
  }

  // The union of charts a and b, judged: the larger chart held (parameterizeHeld), else (or
  // where that fails the density bounds) the whole union solved. Held unions that failed
  // otherwise rarely pass whole (the ship: 7 of 359 that folded, overlapped or stretched, 174
  // of 802 beyond the density bounds).
  void tryUnion(std::uint32_t a, std::uint32_t b, Union& out) const {
    const std::vector<Chart>& cs = charts_.charts;
    const double density =
        static_cast<double>(options_.texelsPerUnit) * scene_.instances[cs[a].instance].texelScale;
    // No triangle of the union stretches more than kMaxTriangleStretch, or than the most any
    // triangle of the two charts did.
    const double stretchCap =
        std::max(kMaxTriangleStretch, std::max(metrics_[a].worstStretch, metrics_[b].worstStretch));
    std::vector<std::uint32_t> g = cs[a].triangles;
    g.insert(g.end(), cs[b].triangles.begin(), cs[b].triangles.end());
    Draft draft;
    const bool held = parameterizeHeld(a, b, draft);
    if (held) out.verdict = judge(g, density, stretchCap, draft, out.metrics);
    if (!held || out.verdict == Verdict::kFailsDensity) {
      draft = Draft{};
      if (!parameterize(g, density, draft.uv)) return;
      out.verdict = judge(g, density, stretchCap, draft, out.metrics);
    }
    if (out.verdict != Verdict::kStrict && out.verdict != Verdict::kRelaxed) return;
    glm::dvec2 lo(INFINITY);
    for (const glm::dvec2& p : draft.uv) lo = glm::min(lo, p);
    const glm::dvec2 shift = glm::floor(lo);
    out.chart.instance = cs[a].instance;
    out.chart.planar = false;
    out.chart.triangles = std::move(g);
    out.chart.uvs.reserve(draft.uv.size());
    for (const glm::dvec2& p : draft.uv) out.chart.uvs.push_back(glm::vec2(p - shift));
  }

  // The metrics of triangle t with UVs q (texels).
  TriangleMetric metricOf(std::uint32_t t, const glm::dvec2* q, double density) const {
    const glm::dvec3 p[3] = {triangleCorner(scene_, t, 0), triangleCorner(scene_, t, 1),
                             triangleCorner(scene_, t, 2)};
    const Distortion d = triangleDistortion(p, q);
    return {0.5 * glm::length(glm::cross(p[1] - p[0], p[2] - p[0])), d.density() / density,
            d.stretch()};
  }

  // A chart's metrics, from its UVs (texels).
  ChartMetrics measure(const Chart& chart) const {
    const double density =
        static_cast<double>(options_.texelsPerUnit) * scene_.instances[chart.instance].texelScale;
    ChartMetrics out;
    out.triangles.resize(chart.triangles.size());
    for (std::size_t i = 0; i < chart.triangles.size(); ++i) {
      const glm::dvec2 q[3] = {glm::dvec2(chart.uvs[3 * i]), glm::dvec2(chart.uvs[3 * i + 1]),
                               glm::dvec2(chart.uvs[3 * i + 2])};
      const glm::dvec2 e1 = q[1] - q[0], e2 = q[2] - q[0];
      TriangleMetric m = metricOf(chart.triangles[i], q, density);
      if (!(e1.x * e2.y - e1.y * e2.x > 0) || !std::isfinite(m.stretch)) out.folds = true;
      if (std::isfinite(m.stretch))
        out.worstStretch = std::max(out.worstStretch, m.stretch);
      else
        m.stretch = 1.0;
      const double deviation = m.ratio - 1.0;
      out.sums.area += m.area;
      out.sums.deviationSq += deviation * deviation * m.area;
      out.sums.stretch += m.stretch * m.area;
      out.triangles[i] = m;
    }
    return out;
  }

  // Per thread, by corner key: a chart vertex's index (valid while its stamp is the call's),
  // and per triangle a stamp.
  struct Numbering {
    std::vector<std::uint32_t> index, stamp, triangleStamp;
    std::uint32_t call = 0;
  };
  Numbering& numbering() const {
    static thread_local Numbering numbering;
    if (numbering.index.size() != 2 * scene_.positions.size() ||
        numbering.triangleStamp.size() != scene_.triangles.size()) {
      numbering.index.assign(2 * scene_.positions.size(), 0);
      numbering.stamp.assign(2 * scene_.positions.size(), 0);
      numbering.triangleStamp.assign(scene_.triangles.size(), 0);
      numbering.call = 0;
    }
    ++numbering.call;
    return numbering;
  }

  // The union of charts a and b by LSCM with the larger chart held where it is, but for
  // kRelaxRings rings of its vertices round the seam, which move with the smaller chart's: a
  // solve the size of the smaller chart, in the larger's UVs (texels). False where the larger
  // chart folds or too little of it is held.
  // Long: the free vertices ring by ring, the system, the solve, the draft.
  bool parameterizeHeld(std::uint32_t a, std::uint32_t b, Draft& draft) const {
    const std::vector<Chart>& cs = charts_.charts;
    const bool aBig = cs[a].triangles.size() >= cs[b].triangles.size();
    const std::uint32_t big = aBig ? a : b;
    const Chart& small = aBig ? cs[b] : cs[a];
    if (metrics_[big].folds) return false;
    Numbering& num = numbering();
    std::vector<glm::dvec3> positions;
    std::vector<std::uint32_t> frontier, next, system;  // keys; the larger chart's triangles
    auto freeKey = [&](std::uint32_t key, std::uint32_t t, int k) {
      num.stamp[key] = num.call;
      num.index[key] = static_cast<std::uint32_t>(positions.size());
      positions.push_back(triangleCorner(scene_, t, k));
    };
    // Ring 0: the smaller chart's vertices (so the seam's); then rings into the larger one.
    for (std::uint32_t t : small.triangles)
      for (int k = 0; k < 3; ++k)
        if (num.stamp[keys_[t][k]] != num.call) {
          freeKey(keys_[t][k], t, k);
          frontier.push_back(keys_[t][k]);
        }
    for (int ring = 0; ring <= kRelaxRings; ++ring) {
      next.clear();
      for (std::uint32_t key : frontier)
        for (std::uint32_t e = keyStart_[key]; e < keyStart_[key + 1]; ++e) {
          const std::uint32_t t = keyTriangles_[e];
          if (charts_.chartOfTriangle[t] != static_cast<std::int32_t>(big) ||
              num.triangleStamp[t] == num.call)
            continue;
          num.triangleStamp[t] = num.call;
          system.push_back(t);
          if (ring == kRelaxRings) continue;
          for (int k = 0; k < 3; ++k)
            if (num.stamp[keys_[t][k]] != num.call) {
              freeKey(keys_[t][k], t, k);
              next.push_back(keys_[t][k]);
            }
        }
      frontier.swap(next);
    }
    // The system: the smaller chart's triangles, and the larger one's that touch a free vertex
    // (one held vertex per held corner).
    const std::size_t freeCount = positions.size();
    const Chart& bigChart = cs[big];
    std::vector<glm::uvec3> triangles;
    std::vector<glm::dvec2> held;
    triangles.reserve(small.triangles.size() + system.size());
    for (std::uint32_t t : small.triangles)
      triangles.emplace_back(num.index[keys_[t][0]], num.index[keys_[t][1]],
                             num.index[keys_[t][2]]);
    for (std::uint32_t t : system) {
      glm::uvec3 tri;
      for (int k = 0; k < 3; ++k) {
        if (num.stamp[keys_[t][k]] == num.call) {
          tri[k] = num.index[keys_[t][k]];
          continue;
        }
        tri[k] = static_cast<std::uint32_t>(positions.size());
        positions.push_back(triangleCorner(scene_, t, k));
        held.push_back(glm::dvec2(bigChart.uvs[3 * slot_[t] + k]));
      }
      triangles.push_back(tri);
    }
    if (held.size() < 2) return false;
    const std::vector<glm::dvec2> solved = lscmHeld(positions, triangles, freeCount, held);
    if (solved.empty()) return false;
    // The draft: every triangle as its chart had it, then the moved ones' free corners.
    const std::size_t n = cs[a].triangles.size() + cs[b].triangles.size();
    draft.uv.resize(3 * n);
    draft.moved.assign(n, 0);
    draft.metric.resize(n);
    const std::size_t bigOffset = aBig ? 0 : cs[a].triangles.size();
    const std::size_t smallOffset = aBig ? cs[a].triangles.size() : 0;
    for (std::size_t c = 0; c < 3 * bigChart.triangles.size(); ++c)
      draft.uv[3 * bigOffset + c] = glm::dvec2(bigChart.uvs[c]);
    std::copy(metrics_[big].triangles.begin(), metrics_[big].triangles.end(),
              draft.metric.begin() + static_cast<std::ptrdiff_t>(bigOffset));
    auto place = [&](std::size_t i, std::uint32_t t) {
      draft.moved[i] = 1;
      for (int k = 0; k < 3; ++k)
        if (num.stamp[keys_[t][k]] == num.call)
          draft.uv[3 * i + k] = solved[num.index[keys_[t][k]]];
    };
    for (std::size_t i = 0; i < small.triangles.size(); ++i)
      place(smallOffset + i, small.triangles[i]);
    for (std::uint32_t t : system) place(bigOffset + slot_[t], t);
    return true;
  }

  // LSCM over welded vertices (a sliver whose short edge welded shut keeps its own corners), as
  // unwrap parameterizes curved charts; UVs in texels, 3 per triangle.
  bool parameterize(const std::vector<std::uint32_t>& g, double density,
                    std::vector<glm::dvec2>& uv) const {
    Numbering& num = numbering();
    std::vector<glm::dvec3> positions;
    std::vector<glm::uvec3> triangles;
    triangles.reserve(g.size());
    for (std::uint32_t t : g) {
      glm::uvec3 tri;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t key = keys_[t][k];
        if (num.stamp[key] != num.call) {
          num.stamp[key] = num.call;
          num.index[key] = static_cast<std::uint32_t>(positions.size());
          positions.push_back(triangleCorner(scene_, t, k));
        }
        tri[k] = num.index[key];
      }
      triangles.push_back(tri);
    }
    const std::vector<glm::dvec2> solved = lscm(positions, triangles);
    if (solved.empty()) return false;
    uv.clear();
    for (const glm::uvec3& tri : triangles)
      for (int k = 0; k < 3; ++k) uv.push_back(solved[tri[k]] * density);
    return true;
  }

  // Judges a union's draft, scaled so that its UV area is its 3D area at the target density:
  // no fold, the density within maxDensityDeviation (area-weighted RMS; three times that on any
  // triangle), the mean stretch within maxStretch and each triangle's within stretchCap, no
  // overlap; or within the relaxed bounds (kRelaxed). Fills `metrics` and scales the draft's
  // UVs where it passes.
  // Long: the bounds, one after another, as unwrap's own acceptance has them.
  Verdict judge(const std::vector<std::uint32_t>& g, double density, double stretchCap,
                Draft& draft, ChartMetrics& metrics) const {
    const double maxDeviation = kRelaxed * options_.maxDensityDeviation;
    const double maxStretch = 1.0 + kRelaxed * (options_.maxStretch - 1.0);
    draft.metric.resize(g.size());
    double area = 0.0, ratioSum = 0.0, ratioSqSum = 0.0, stretchSum = 0.0, worst = 0.0;
    double lowRatio = INFINITY, highRatio = 0.0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      TriangleMetric& m = draft.metric[i];
      if (draft.moved.empty() || draft.moved[i]) {
        const glm::dvec2* q = &draft.uv[3 * i];
        const glm::dvec2 e1 = q[1] - q[0], e2 = q[2] - q[0];
        if (!(e1.x * e2.y - e1.y * e2.x > 0)) return Verdict::kFails;  // folded
        m = metricOf(g[i], q, density);
        if (!(m.stretch <= stretchCap)) return Verdict::kFails;
      }
      area += m.area;
      ratioSum += m.ratio * m.area;
      ratioSqSum += m.ratio * m.ratio * m.area;
      stretchSum += m.stretch * m.area;
      worst = std::max(worst, m.stretch);
      lowRatio = std::min(lowRatio, m.ratio);
      highRatio = std::max(highRatio, m.ratio);
    }
    if (!(area > 0) || !(ratioSqSum > 0)) return Verdict::kFails;
    // UV area = density^2 x the sum of area x ratio^2.
    const double scale = std::sqrt(area / ratioSqSum);
    const double deviationSq =
        std::max(0.0, scale * scale * ratioSqSum - 2.0 * scale * ratioSum + area);
    const double worstDeviation =
        std::max(std::abs(scale * highRatio - 1.0), std::abs(scale * lowRatio - 1.0));
    const double rms = std::sqrt(deviationSq / area), mean = stretchSum / area;
    if (worstDeviation > 3.0 * maxDeviation || rms > maxDeviation) return Verdict::kFailsDensity;
    if (mean > maxStretch || anyOverlap(draft.uv, draft.moved)) return Verdict::kFails;
    for (glm::dvec2& p : draft.uv) p *= scale;
    for (TriangleMetric& m : draft.metric) m.ratio *= scale;
    metrics.triangles = std::move(draft.metric);
    metrics.sums = {area, deviationSq, stretchSum};
    metrics.worstStretch = worst;
    metrics.folds = false;
    const bool strict = rms <= options_.maxDensityDeviation && mean <= options_.maxStretch &&
                        worstDeviation <= 3.0 * options_.maxDensityDeviation;
    return strict ? Verdict::kStrict : Verdict::kRelaxed;
  }

  const Scene& scene_;
  const Adjacency& adjacency_;
  const UnwrapOptions& options_;
  Charts& charts_;
  std::vector<std::uint8_t> alive_;
  std::vector<ChartMetrics> metrics_;                   // per chart
  std::vector<std::map<std::uint32_t, Link>> links_;    // per chart: its neighbours
  Distortions total_;                                   // over the scene's charts
  std::vector<std::array<std::uint32_t, 3>> keys_;      // per triangle: its corners' keys
  std::vector<std::uint32_t> slot_;                     // per triangle: its place in its chart
  std::vector<std::uint32_t> keyStart_, keyTriangles_;  // per key: the triangles using it
  // Pairs (lower index first) whose union failed: not tried again, even after one of the two
  // grew (retrying re-solved a large chart's union round after round for a few merges more:
  // the ship, 5716 charts against 5730 for half the merging time).
  std::set<std::pair<std::uint32_t, std::uint32_t>> failed_;
};

}  // namespace

void mergeNeighbourCharts(const Scene& scene, const Adjacency& adjacency,
                          const UnwrapOptions& options, Charts& charts) {
  if (charts.mode != UnwrapMode::Charts) return;
  Merger(scene, adjacency, options, charts).run();
}

}  // namespace lightbake

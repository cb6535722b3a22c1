// Chart merging: after the charts of a scene are grown (planar groups, curved regions split by
// bisection), neighbouring charts are joined wherever an LSCM (Levy et al. 2002) of their union
// keeps the bounds every curved chart keeps (UnwrapOptions::maxStretch, maxDensityDeviation, no
// fold, no overlap): a small planar group beside a curved region, the cut pieces of a plank, the
// halves that bisection left. Charts are only joined across edges whose faces turn by less than
// half the curved cone (UnwrapOptions::curvedConeDegrees): a crease (a box's edge) stays a chart
// border, as the planar groups have it. The union's normals may spread wider than the cone that
// curved regions grow in: the LSCM's bounds are what a chart must keep.
//
// Rounds: the pairs of neighbouring charts, by the edges they share (most first; ties: lower
// indices), one merge per chart a round; each round's unions are parameterized in parallel and
// applied in that order, so the result does not depend on the thread count. A pair whose union
// failed is not tried again, though one of its charts grow later.
#include "unwrap/chart_merge.h"

#include <algorithm>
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

// Does any pair of the triangles (UVs at 3i..3i+2) overlap? A uniform grid over their bounds,
// laid out flat (counts, then offsets): each pair that shares a cell is tested once.
bool anyOverlap(const std::vector<glm::dvec2>& uv) {
  const std::size_t n = uv.size() / 3;
  glm::dvec2 lo(INFINITY), hi(-INFINITY);
  for (const glm::dvec2& p : uv) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::dvec2 extent = glm::max(hi - lo, glm::dvec2(1e-12));
  const double cell =
      std::max(std::sqrt(extent.x * extent.y / (2.0 * n)), std::max(extent.x, extent.y) / 1024.0);
  const int nx = std::max(1, std::min(1024, static_cast<int>(std::ceil(extent.x / cell))));
  const int ny = std::max(1, std::min(1024, static_cast<int>(std::ceil(extent.y / cell))));
  std::vector<glm::ivec4> range(n);  // x0, x1, y0, y1
  for (std::uint32_t i = 0; i < n; ++i) {
    glm::dvec2 a = uv[3 * i], b = uv[3 * i];
    for (int k = 1; k < 3; ++k) {
      a = glm::min(a, uv[3 * i + k]);
      b = glm::max(b, uv[3 * i + k]);
    }
    range[i] = {std::clamp(static_cast<int>((a.x - lo.x) / cell), 0, nx - 1),
                std::clamp(static_cast<int>((b.x - lo.x) / cell), 0, nx - 1),
                std::clamp(static_cast<int>((a.y - lo.y) / cell), 0, ny - 1),
                std::clamp(static_cast<int>((b.y - lo.y) / cell), 0, ny - 1)};
  }
  auto forCells = [&](std::uint32_t i, auto&& f) {
    for (int y = range[i].z; y <= range[i].w; ++y)
      for (int x = range[i].x; x <= range[i].y; ++x) f(static_cast<std::size_t>(y) * nx + x);
  };
  std::vector<std::uint32_t> start(static_cast<std::size_t>(nx) * ny + 1, 0);
  for (std::uint32_t i = 0; i < n; ++i) forCells(i, [&](std::size_t c) { ++start[c + 1]; });
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1), members(start.back());
  std::vector<std::uint32_t> stamp(n, UINT32_MAX);
  for (std::uint32_t i = 0; i < n; ++i) {
    bool overlap = false;
    forCells(i, [&](std::size_t c) {
      for (std::uint32_t k = start[c]; k < fill[c] && !overlap; ++k) {
        const std::uint32_t j = members[k];
        if (stamp[j] == i) continue;
        stamp[j] = i;
        overlap = trianglesOverlap(&uv[3 * i], &uv[3 * j]);
      }
      members[fill[c]++] = i;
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

class Merger {
 public:
  Merger(const Scene& scene, const Adjacency& adjacency, const UnwrapOptions& options,
         Charts& charts)
      : scene_(scene), adjacency_(adjacency), options_(options), charts_(charts) {}

  void run() {
    std::vector<Chart>& cs = charts_.charts;
    alive_.assign(cs.size(), 1);
    stats_.resize(cs.size());
    worstStretch_.resize(cs.size());
    linkNeighbours();
    for (std::size_t c = 0; c < cs.size(); ++c) {
      stats_[c] = measure(cs[c]);
      worstStretch_[c] = worstStretch(cs[c]);
      total_.area += stats_[c].area;
      total_.deviationSq += stats_[c].deviationSq;
      total_.stretch += stats_[c].stretch;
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
    std::vector<Chart> unions(pairs.size());
    std::vector<Distortions> unionStats(pairs.size());
    std::vector<double> unionWorst(pairs.size(), 0.0);
    std::vector<std::uint8_t> passed(pairs.size(), 0);  // 1: within the bounds, 2: relaxed ones
    tbb::parallel_for(std::size_t(0), pairs.size(), [&](std::size_t k) {
      passed[k] = tryUnion(pairs[k].a, pairs[k].b, unions[k], unionStats[k]);
      if (passed[k]) unionWorst[k] = worstStretch(unions[k]);
    });
    bool merged = false;
    std::vector<Chart>& cs = charts_.charts;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const auto [a, b, shared] = pairs[k];
      const Distortions& u = unionStats[k];
      Distortions after = total_;
      after.deviationSq += u.deviationSq - stats_[a].deviationSq - stats_[b].deviationSq;
      after.stretch += u.stretch - stats_[a].stretch - stats_[b].stretch;
      // A union within only the relaxed bounds must leave the scene within its own.
      const bool fits = after.deviationSq <= after.area * kSceneDeviation * kSceneDeviation &&
                        after.stretch <= after.area * kSceneStretch;
      if (!passed[k] || (passed[k] == 2 && !fits)) {
        failed_.insert({a, b});
        continue;
      }
      total_.deviationSq = after.deviationSq;
      total_.stretch = after.stretch;
      stats_[a] = u;
      worstStretch_[a] = unionWorst[k];
      moveLinks(a, b);
      for (std::uint32_t t : cs[b].triangles)
        charts_.chartOfTriangle[t] = static_cast<std::int32_t>(a);
      cs[a] = std::move(unions[k]);
      cs[b] = Chart{};
      alive_[b] = 0;
      merged = true;
    }
    return merged;
  }

  // The union of charts a and b, parameterized by LSCM: 1 when it keeps the bounds, 2 when only
  // the relaxed ones (kRelaxed), else 0.
  int tryUnion(std::uint32_t a, std::uint32_t b, Chart& out, Distortions& stats) const {
    const std::vector<Chart>& cs = charts_.charts;
    std::vector<std::uint32_t> g = cs[a].triangles;
    g.insert(g.end(), cs[b].triangles.begin(), cs[b].triangles.end());
    const double density =
        static_cast<double>(options_.texelsPerUnit) * scene_.instances[cs[a].instance].texelScale;
    // No triangle of the union stretches more than kMaxTriangleStretch, or than the most any
    // triangle of the two charts did.
    const double stretchCap =
        std::max(kMaxTriangleStretch, std::max(worstStretch_[a], worstStretch_[b]));
    std::vector<glm::dvec2> uv;
    if (!parameterize(g, density, uv)) return 0;
    const int tier = acceptable(g, uv, density, stretchCap, stats);
    if (tier == 0) return 0;
    glm::dvec2 lo(INFINITY);
    for (const glm::dvec2& p : uv) lo = glm::min(lo, p);
    const glm::dvec2 shift = glm::floor(lo);
    out.instance = cs[a].instance;
    out.planar = false;
    out.triangles = std::move(g);
    out.uvs.reserve(uv.size());
    for (const glm::dvec2& p : uv) out.uvs.push_back(glm::vec2(p - shift));
    return tier;
  }

  // Calls f(distortion, 3D area) for each triangle of the chart, from its UVs (texels).
  template <typename F>
  void forEachDistortion(const Chart& chart, F&& f) const {
    for (std::size_t i = 0; i < chart.triangles.size(); ++i) {
      const std::uint32_t t = chart.triangles[i];
      const glm::dvec3 p[3] = {triangleCorner(scene_, t, 0), triangleCorner(scene_, t, 1),
                               triangleCorner(scene_, t, 2)};
      const glm::dvec2 q[3] = {glm::dvec2(chart.uvs[3 * i]), glm::dvec2(chart.uvs[3 * i + 1]),
                               glm::dvec2(chart.uvs[3 * i + 2])};
      f(triangleDistortion(p, q), 0.5 * glm::length(glm::cross(p[1] - p[0], p[2] - p[0])));
    }
  }

  // The most any triangle of the chart stretches (finite ones; 0 when none is).
  double worstStretch(const Chart& chart) const {
    double worst = 0.0;
    forEachDistortion(chart, [&](const Distortion& d, double) {
      if (std::isfinite(d.stretch())) worst = std::max(worst, d.stretch());
    });
    return worst;
  }

  // A chart's distortion sums.
  Distortions measure(const Chart& chart) const {
    const double density =
        static_cast<double>(options_.texelsPerUnit) * scene_.instances[chart.instance].texelScale;
    Distortions out;
    forEachDistortion(chart, [&](const Distortion& d, double area) {
      const double deviation = d.density() / density - 1.0;
      out.area += area;
      out.deviationSq += deviation * deviation * area;
      out.stretch += (std::isfinite(d.stretch()) ? d.stretch() : 1.0) * area;
    });
    return out;
  }

  // LSCM over welded vertices (a sliver whose short edge welded shut keeps its own corners), as
  // unwrap parameterizes curved charts; UVs in texels, 3 per triangle.
  bool parameterize(const std::vector<std::uint32_t>& g, double density,
                    std::vector<glm::dvec2>& uv) const {
    // Chart vertex per welded vertex (0 ..) and per own corner (1 ..): kept per thread, each
    // entry valid while its stamp is this call's.
    struct Numbering {
      std::vector<std::uint32_t> index, stamp;
      std::uint32_t call = 0;
    };
    static thread_local Numbering numbering;
    Numbering& num = numbering;
    if (num.index.size() != 2 * scene_.positions.size()) {
      num.index.assign(2 * scene_.positions.size(), 0);
      num.stamp.assign(2 * scene_.positions.size(), 0);
      num.call = 0;
    }
    ++num.call;
    std::vector<glm::dvec3> positions;
    std::vector<glm::uvec3> triangles;
    triangles.reserve(g.size());
    for (std::uint32_t t : g) {
      std::size_t key[3];
      for (int k = 0; k < 3; ++k) key[k] = adjacency_.weldedVertex[scene_.triangles[t][k]];
      if (key[0] == key[1] || key[1] == key[2] || key[0] == key[2])
        for (int k = 0; k < 3; ++k) key[k] = scene_.positions.size() + scene_.triangles[t][k];
      glm::uvec3 tri;
      for (int k = 0; k < 3; ++k) {
        if (num.stamp[key[k]] != num.call) {
          num.stamp[key[k]] = num.call;
          num.index[key[k]] = static_cast<std::uint32_t>(positions.size());
          positions.push_back(triangleCorner(scene_, t, k));
        }
        tri[k] = num.index[key[k]];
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

  // No fold, the density within maxDensityDeviation (area-weighted RMS; three times that on any
  // triangle), the mean stretch within maxStretch and each triangle's within stretchCap, no
  // overlap.
  int acceptable(const std::vector<std::uint32_t>& g, const std::vector<glm::dvec2>& uv,
                 double density, double stretchCap, Distortions& stats) const {
    const double maxDeviation = kRelaxed * options_.maxDensityDeviation;
    const double maxStretch = 1.0 + kRelaxed * (options_.maxStretch - 1.0);
    double stretchSum = 0.0, areaSum = 0.0, deviationSq = 0.0, worstDeviation = 0.0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      const std::uint32_t t = g[i];
      const glm::dvec3 p[3] = {triangleCorner(scene_, t, 0), triangleCorner(scene_, t, 1),
                               triangleCorner(scene_, t, 2)};
      const glm::dvec2* q = &uv[3 * i];
      const glm::dvec2 e1 = q[1] - q[0], e2 = q[2] - q[0];
      if (!(e1.x * e2.y - e1.y * e2.x > 0)) return 0;
      const Distortion d = triangleDistortion(p, q);
      const double deviation = d.density() / density - 1.0;
      if (std::abs(deviation) > 3.0 * maxDeviation) return 0;
      if (!(d.stretch() <= stretchCap)) return 0;
      worstDeviation = std::max(worstDeviation, std::abs(deviation));
      const double area = 0.5 * glm::length(glm::cross(p[1] - p[0], p[2] - p[0]));
      deviationSq += deviation * deviation * area;
      stretchSum += d.stretch() * area;
      areaSum += area;
    }
    if (!(areaSum > 0)) return 0;
    const double rms = std::sqrt(deviationSq / areaSum), mean = stretchSum / areaSum;
    if (rms > maxDeviation || mean > maxStretch || anyOverlap(uv)) return 0;
    stats = {areaSum, deviationSq, stretchSum};
    const bool strict = rms <= options_.maxDensityDeviation && mean <= options_.maxStretch &&
                        worstDeviation <= 3.0 * options_.maxDensityDeviation;
    return strict ? 1 : 2;
  }

  const Scene& scene_;
  const Adjacency& adjacency_;
  const UnwrapOptions& options_;
  Charts& charts_;
  std::vector<std::uint8_t> alive_;
  std::vector<Distortions> stats_;                    // per chart
  std::vector<double> worstStretch_;                  // per chart: worstStretch
  std::vector<std::map<std::uint32_t, Link>> links_;  // per chart: its neighbours
  Distortions total_;                                 // over the scene's charts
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

// Seam stitching: along every edge where two charts meet on a smooth surface, bilinear lookups
// from the two sides are made to agree by a small sparse least-squares problem over the texels
// they read, with a weak pull towards the baked values (Iwanicki, "Lighting Technology of The
// Last of Us", 2013; Unity's "Stitch Seams" does the same).
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include <tbb/parallel_for.h>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include <lightbake/error.h>

#include "core/check.h"
#include "core/disjoint_sets.h"
#include "core/math.h"
#include "geometry/adjacency.h"
#include "post_internal.h"

namespace lightbake::post {

namespace {

// Two sides of an edge are one smooth surface when their shading normals agree this closely at
// both ends; across a sharper crease the light may rightly differ and is left alone.
const double kSeamNormalCos = std::cos(2.0 * kPi / 180.0);
// Faces whose geometric normals differ by more than 120 degrees are folded back onto each other
// (broken or two-faced geometry with copied normals): their light has nothing in common.
constexpr double kFoldCos = -0.5;
// Corners closer than this in texels on the same page are one UV: no seam.
constexpr double kSameUvTexels = 1e-3;
// Points compared along an edge, per texel of its longer side, and at least this many per edge,
// so that a seam shorter than a texel is still compared at its middle and towards both ends.
constexpr double kSamplesPerTexel = 3.0;
constexpr int kMinSamplesPerEdge = 3;
// Weight of keeping a texel at its baked value against one sample's disagreement. Small, so
// the solution is close to the least change of the baked values that makes the seams agree
// (steps well under 1%); not zero, so the system stays positive definite (and well conditioned
// in double) and texels the seams do not constrain stay where they were.
constexpr double kRegularization = 1e-5;
// Relative steps are taken against max(mean of the two sides, this fraction of the mean
// covered luminance), so that near-black regions do not dominate the figures.
constexpr double kDarkFraction = 1e-3;
// ... and against at least this, so that a page black everywhere gives finite figures.
constexpr double kDarkFloor = 1e-12;
// Rows are weighed by the mean covered level over their own (see seamSystem), that level taken
// as at least this fraction of the mean.
constexpr double kRowLevelFloor = 1e-3;
// Most rounds of the non-negative solve per channel (holding negative texels at zero, letting
// go of held ones that want to rise); ten to thirty on a game level.
constexpr int kActiveSetRounds = 64;
// Times a held texel may be let go: holding and letting go of all violations at once can cycle;
// with this bound the rounds end in a solution that holds every texel at or above zero (a held
// texel that would still rise is left at zero: the others close the seams around it).
constexpr std::uint8_t kReleases = 2;
// A held texel is let go only when its gradient says rising lowers the objective by more than
// rounding does: this fraction of the regularization.
constexpr double kReleaseGradient = kRegularization * 1e-9;
// Factorizations kept for reuse by later channels (each is of one set of held texels).
constexpr std::size_t kKeptFactorizations = 8;

// Luminance of a texel's E/pi, in double.
double texelLuminance(const PageView& view, std::size_t texel) {
  return luminance(glm::dvec3(view.page->irradianceOverPi[texel]));
}

// One texel of one page, as an unknown of the system.
struct TexelRef {
  std::uint32_t page;
  std::uint32_t texel;
  bool operator<(const TexelRef& o) const {
    return page < o.page || (page == o.page && texel < o.texel);
  }
};

struct Term {
  TexelRef texel;
  double weight;  // positive on side A, negative on side B
};

// A point of a seam: lookup(A) - lookup(B) as a sum over the covered texels they read.
using SeamSample = std::vector<Term>;

// Bilinear lookup of page `page` at `uv` (in texels) as weighted texels, clamped to the page as
// a CLAMP_TO_EDGE sampler does; padding texels are replaced by the covered texels dilation copies
// into them.
void addLookup(const PageView& view, std::uint32_t page, const std::vector<std::int32_t>* sources,
               const glm::dvec2& uv, double sign, SeamSample& out) {
  const int width = view.page->width, height = view.page->height;
  const glm::dvec2 q = uv - 0.5;
  const double fx = q.x - std::floor(q.x), fy = q.y - std::floor(q.y);
  const int x0 = static_cast<int>(std::floor(q.x)), y0 = static_cast<int>(std::floor(q.y));
  for (int k = 0; k < 4; ++k) {
    const int dx = k & 1, dy = k >> 1;
    const double w = (dx ? fx : 1.0 - fx) * (dy ? fy : 1.0 - fy);
    if (w == 0.0) continue;
    const int x = std::clamp(x0 + dx, 0, width - 1), y = std::clamp(y0 + dy, 0, height - 1);
    std::int32_t texel = y * width + x;
    if (sources && (*sources)[static_cast<std::size_t>(texel)] >= 0)
      texel = (*sources)[static_cast<std::size_t>(texel)];
    out.push_back({{page, static_cast<std::uint32_t>(texel)}, sign * w});
  }
}

// Relative step of each sample between its two sides, for the stats.
void measure(const std::vector<SeamSample>& samples, const std::vector<PageView>& pages,
             double dark, double& maxStep, double& meanStep) {
  maxStep = meanStep = 0.0;
  for (const SeamSample& s : samples) {
    double a = 0.0, b = 0.0;
    for (const Term& t : s) {
      const double v = texelLuminance(pages[t.texel.page], t.texel.texel);
      (t.weight > 0 ? a : b) += std::abs(t.weight) * v;
    }
    const double step = std::abs(a - b) / std::max(0.5 * (a + b), dark);
    maxStep = std::max(maxStep, step);
    meanStep += step;
  }
  if (!samples.empty()) meanStep /= static_cast<double>(samples.size());
}

// The stitched values of one block of unknowns (texels that seams tie together), every channel
// (column of `baked`) solved for x >= 0 against the normal equations `normal`.
Eigen::MatrixXd solveNonNegative(const Eigen::SparseMatrix<double>& normal,
                                 const Eigen::MatrixXd& baked) {
  const int n = static_cast<int>(baked.rows()), channels = static_cast<int>(baked.cols());
  // Light is never negative, but the unconstrained optimum can be where one side is black. Each
  // channel is solved with x >= 0 by an active set (Lawson and Hanson's NNLS, all violations
  // at once): texels driven negative are held at zero and the rest solved again; a held texel
  // whose gradient says the objective falls as it rises is let go again; until neither
  // happens. Holding a texel at zero only drops its row and column (its value is 0), and
  // all-zero is always feasible (every seam agrees there), so the constrained optimum still
  // closes the seams to within the regularization: no clamp reopens them afterwards. Channels
  // that hold the same texels (grey light, sampled = total) share a factorization.
  std::map<std::vector<std::uint8_t>,
           std::unique_ptr<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>>
      factors;
  auto solveFree = [&](const std::vector<std::uint8_t>& held, const Eigen::VectorXd& rhs) {
    std::vector<int> freeIndex(static_cast<std::size_t>(n), -1);
    int m = 0;
    for (int i = 0; i < n; ++i)
      if (!held[static_cast<std::size_t>(i)]) freeIndex[static_cast<std::size_t>(i)] = m++;
    if (m == 0) return Eigen::VectorXd::Zero(n).eval();
    if (factors.size() >= kKeptFactorizations && !factors.count(held)) factors.clear();
    auto& solver = factors[held];
    if (!solver) {
      std::vector<Eigen::Triplet<double>> kept;
      for (int k = 0; k < normal.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator it(normal, k); it; ++it) {
          const int fi = freeIndex[static_cast<std::size_t>(it.row())],
                    fj = freeIndex[static_cast<std::size_t>(it.col())];
          if (fi >= 0 && fj >= 0) kept.emplace_back(fi, fj, it.value());
        }
      Eigen::SparseMatrix<double> sub(m, m);
      sub.setFromTriplets(kept.begin(), kept.end());
      solver = std::make_unique<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>(sub);
      // Positive definite by construction (the pull towards the baked values is on every
      // unknown), so a failed factorization is a bug.
      LB_CHECK(solver->info() == Eigen::Success) << "the seam-stitching system did not factorize";
    }
    Eigen::VectorXd b(m);
    for (int i = 0; i < n; ++i)
      if (freeIndex[static_cast<std::size_t>(i)] >= 0)
        b(freeIndex[static_cast<std::size_t>(i)]) = rhs(i);
    const Eigen::VectorXd solved = solver->solve(b);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i)
      if (freeIndex[static_cast<std::size_t>(i)] >= 0)
        x(i) = solved(freeIndex[static_cast<std::size_t>(i)]);
    return x.eval();
  };
  Eigen::MatrixXd value(n, channels);
  for (int c = 0; c < channels; ++c) {
    const Eigen::VectorXd rhs = kRegularization * baked.col(c);
    std::vector<std::uint8_t> held(static_cast<std::size_t>(n), 0),
        releases(static_cast<std::size_t>(n), 0);
    Eigen::VectorXd x;
    for (int round = 0; round < kActiveSetRounds; ++round) {
      x = solveFree(held, rhs);
      bool changed = false;
      for (int i = 0; i < n; ++i)
        if (x(i) < 0.0) {
          held[static_cast<std::size_t>(i)] = 1;
          x(i) = 0.0;
          changed = true;
        }
      if (!changed) {
        // The gradient of the objective (halved) at held texels: negative, rising would help.
        const Eigen::VectorXd gradient = normal * x - rhs;
        for (int i = 0; i < n; ++i)
          if (held[static_cast<std::size_t>(i)] &&
              releases[static_cast<std::size_t>(i)] < kReleases &&
              gradient(i) < -kReleaseGradient) {
            held[static_cast<std::size_t>(i)] = 0;
            ++releases[static_cast<std::size_t>(i)];
            changed = true;
          }
      }
      if (!changed) break;
    }
    value.col(c) = x.cwiseMax(0.0);
  }
  return value;
}

// The page of triangle t (page 0 where the atlas records none).
std::uint32_t pageOf(const Atlas& atlas, std::size_t t) {
  return static_cast<std::uint32_t>(atlas.uvs.trianglePage.empty() ? 0 : atlas.uvs.trianglePage[t]);
}

// Corner `corner` of triangle t in texels of its page.
glm::dvec2 texelUv(const Atlas& atlas, const std::vector<PageView>& pages, std::size_t t,
                   int corner) {
  const PageView& view = pages[pageOf(atlas, t)];
  return glm::dvec2(atlas.uvs.cornerUVs[3 * t + static_cast<std::size_t>(corner)]) *
         glm::dvec2(view.page->width, view.page->height);
}

glm::dvec3 unitFaceNormal(const Scene& scene, std::size_t t) {
  const glm::uvec3 v = scene.triangles[t];
  return glm::normalize(glm::cross(glm::dvec3(scene.positions[v.y] - scene.positions[v.x]),
                                   glm::dvec3(scene.positions[v.z] - scene.positions[v.x])));
}

// The samples of every seam: edges shared by two charted triangles whose UVs differ there, on a
// smooth surface that is not folded back. `sources` (per page, dilationSources) when padding
// texels are to be seen as the texels dilation copies into them, else null. Counts the edges.
std::vector<SeamSample> seamSamples(const Scene& scene, const Atlas& atlas,
                                    const std::vector<PageView>& pages,
                                    const std::vector<std::vector<std::int32_t>>* sources,
                                    std::size_t& seamEdges) {
  const Adjacency adjacency = buildAdjacency(scene);
  std::vector<SeamSample> samples;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t] || atlas.charts.chartOfTriangle[t] < 0) continue;
    for (int e = 0; e < 3; ++e) {
      const std::int32_t other = adjacency.neighbour[t][static_cast<std::size_t>(e)];
      if (other <= static_cast<std::int32_t>(t)) continue;  // each pair once; -1: a border
      const auto n = static_cast<std::size_t>(other);
      if (atlas.charts.chartOfTriangle[n] < 0) continue;
      // The edge's two corners on each side, matched by welded vertex.
      const int ends[2] = {e, (e + 1) % 3};
      int match[2] = {-1, -1};
      for (int k = 0; k < 2; ++k)
        for (int c = 0; c < 3; ++c)
          if (adjacency.weldedVertex[scene.triangles[n][c]] ==
              adjacency.weldedVertex[scene.triangles[t][ends[k]]])
            match[k] = c;
      if (match[0] < 0 || match[1] < 0) continue;
      glm::dvec2 a[2], b[2];
      bool sameUv = pageOf(atlas, t) == pageOf(atlas, n), smooth = true;
      for (int k = 0; k < 2; ++k) {
        a[k] = texelUv(atlas, pages, t, ends[k]);
        b[k] = texelUv(atlas, pages, n, match[k]);
        sameUv = sameUv && glm::length(a[k] - b[k]) < kSameUvTexels;
        smooth = smooth && glm::dot(glm::dvec3(scene.normals[scene.triangles[t][ends[k]]]),
                                    glm::dvec3(scene.normals[scene.triangles[n][match[k]]])) >=
                               kSeamNormalCos;
      }
      if (sameUv || !smooth ||
          glm::dot(unitFaceNormal(scene, t), unitFaceNormal(scene, n)) < kFoldCos)
        continue;
      ++seamEdges;
      const double length = std::max(glm::length(a[1] - a[0]), glm::length(b[1] - b[0]));
      const int count =
          std::max(kMinSamplesPerEdge, static_cast<int>(std::ceil(kSamplesPerTexel * length)));
      const std::uint32_t pa = pageOf(atlas, t), pb = pageOf(atlas, n);
      for (int s = 0; s < count; ++s) {
        const double f = (s + 0.5) / count;  // not at the corners, where other seams meet
        SeamSample sample;
        addLookup(pages[pa], pa, sources ? &(*sources)[pa] : nullptr, a[0] + f * (a[1] - a[0]), 1.0,
                  sample);
        addLookup(pages[pb], pb, sources ? &(*sources)[pb] : nullptr, b[0] + f * (b[1] - b[0]),
                  -1.0, sample);
        samples.push_back(std::move(sample));
      }
    }
  }
  return samples;
}

// The least-squares system of the seams: one unknown per texel a seam reads, one row per sample.
struct SeamSystem {
  std::vector<TexelRef> unknowns;  // numbered in order of first use
  // Per sample: (unknown, weight), unknowns ascending, a texel read twice (clamped at the page
  // edge, or a shared dilation source) merged.
  std::vector<std::vector<std::pair<int, double>>> rows;
};

// Steps are judged relative to the light there, so each row is weighed by `meanLevel` (the mean
// covered level) over the level its two lookups had as baked (at least `levelFloor`): a seam in a
// corner at 1% of the mean light counts as much, relatively, as one in the open. Weighed in
// absolute terms, the weak pull towards the baked values would win there and leave steps of
// several percent of that little light.
SeamSystem seamSystem(const std::vector<SeamSample>& samples, const std::vector<PageView>& pages,
                      double meanLevel, double levelFloor) {
  SeamSystem system;
  std::map<TexelRef, int> index;
  for (const SeamSample& s : samples)
    for (const Term& term : s)
      if (index.emplace(term.texel, static_cast<int>(system.unknowns.size())).second)
        system.unknowns.push_back(term.texel);
  system.rows.reserve(samples.size());
  for (const SeamSample& s : samples) {
    std::map<int, double> row;
    double level = 0.0;
    for (const Term& term : s) {
      row[index.at(term.texel)] += term.weight;
      level +=
          0.5 * std::abs(term.weight) * texelLuminance(pages[term.texel.page], term.texel.texel);
    }
    const double scale = std::sqrt(meanLevel / std::max(level, levelFloor));
    for (auto& [i, w] : row) w *= scale;
    system.rows.emplace_back(row.begin(), row.end());
  }
  return system;
}

// The stitched values of every unknown (rows of `baked`, one column per channel). Seams tie
// together only the texels their lookups share, so the system falls apart into independent
// blocks (each group of charts that seams join): each is solved alone by the same active set, in
// parallel, and ends on its own rounds, so a texel driven negative re-factorizes its block and
// not the whole level's system.
Eigen::MatrixXd solveSeamSystem(const SeamSystem& system, const Eigen::MatrixXd& baked) {
  const int n = static_cast<int>(baked.rows()), channels = static_cast<int>(baked.cols());
  const auto& rows = system.rows;
  DisjointSets sets(static_cast<std::size_t>(n));
  for (const auto& row : rows)
    for (const auto& [i, w] : row)
      sets.unite(static_cast<std::uint32_t>(row.front().first), static_cast<std::uint32_t>(i));
  std::uint32_t blockCount = 0;
  const std::vector<std::uint32_t> block = sets.denseLabels(&blockCount);
  // Each unknown's index within its block.
  std::vector<int> local(static_cast<std::size_t>(n));
  std::vector<std::vector<int>> members(blockCount);
  for (int i = 0; i < n; ++i) {
    std::vector<int>& mine = members[block[static_cast<std::size_t>(i)]];
    local[static_cast<std::size_t>(i)] = static_cast<int>(mine.size());
    mine.push_back(i);
  }
  std::vector<std::vector<std::size_t>> rowsOf(members.size());
  for (std::size_t r = 0; r < rows.size(); ++r)
    if (!rows[r].empty())
      rowsOf[block[static_cast<std::size_t>(rows[r].front().first)]].push_back(r);

  Eigen::MatrixXd value(n, channels);
  tbb::parallel_for(std::size_t(0), members.size(), [&](std::size_t b) {
    const std::vector<int>& mine = members[b];
    const int m = static_cast<int>(mine.size());
    // Normal equations of  sum over samples (lookup A - lookup B)^2 + lambda |x - baked|^2.
    std::vector<Eigen::Triplet<double>> triplets;
    for (std::size_t r : rowsOf[b])
      for (const auto& [i, wi] : rows[r])
        for (const auto& [j, wj] : rows[r])
          triplets.emplace_back(local[static_cast<std::size_t>(i)],
                                local[static_cast<std::size_t>(j)], wi * wj);
    for (int i = 0; i < m; ++i) triplets.emplace_back(i, i, kRegularization);
    Eigen::SparseMatrix<double> normal(m, m);
    normal.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::MatrixXd mineBaked(m, channels);
    for (int k = 0; k < m; ++k) mineBaked.row(k) = baked.row(mine[static_cast<std::size_t>(k)]);
    const Eigen::MatrixXd solved = solveNonNegative(normal, mineBaked);
    for (int k = 0; k < m; ++k) value.row(mine[static_cast<std::size_t>(k)]) = solved.row(k);
  });
  return value;
}

// Channels solved together: E/pi (3), its sampled part (3), where baked ambient occlusion, and
// for directional light maps lum(E/pi) x (1 + r) (3, LightmapPage::directional r, |r_m| <= 1):
// not negative, and stitched with the light map's own weights, so that r = channel / lum - 1
// after is the ratio of the stitched moments.
constexpr int kLightChannels = 6;
constexpr int kAmbientOcclusionChannel = 6;

int directionalChannel(bool ao) {
  return ao ? kAmbientOcclusionChannel + 1 : kLightChannels;
}

// Then, with shadow masks, LightmapPage::shadowMask's four channels, each in [0, 1].
int shadowMaskChannel(bool ao, bool directional) {
  return directionalChannel(ao) + (directional ? 3 : 0);
}

// The baked values of the unknowns, one row each, one column per channel.
Eigen::MatrixXd bakedValues(const std::vector<PageView>& pages,
                            const std::vector<TexelRef>& unknowns, bool ao, bool directional,
                            bool mask) {
  const int n = static_cast<int>(unknowns.size());
  const int d = directionalChannel(ao);
  const int sm = shadowMaskChannel(ao, directional);
  Eigen::MatrixXd baked(n, mask ? sm + 4 : sm);
  for (int i = 0; i < n; ++i) {
    const LightmapPage& page = *pages[unknowns[static_cast<std::size_t>(i)].page].page;
    const std::size_t texel = unknowns[static_cast<std::size_t>(i)].texel;
    for (int c = 0; c < 3; ++c) {
      baked(i, c) = page.irradianceOverPi[texel][c];
      baked(i, 3 + c) = page.sampledOverPi[texel][c];
    }
    if (ao) baked(i, kAmbientOcclusionChannel) = page.ambientOcclusion[texel];
    if (directional) {
      const double level = std::max(0.0, luminance(glm::dvec3(page.irradianceOverPi[texel])));
      for (int c = 0; c < 3; ++c) baked(i, d + c) = level * (1.0 + page.directional[texel][c]);
    }
    if (mask)
      for (int c = 0; c < 4; ++c) baked(i, sm + c) = page.shadowMask[texel][c];
  }
  return baked;
}

// Writes the stitched values back, light at least 0 and occlusion in [0, 1].
void storeValues(const Eigen::MatrixXd& value, const std::vector<TexelRef>& unknowns, bool ao,
                 bool directional, bool mask, std::vector<PageView>& pages) {
  const int d = directionalChannel(ao);
  const int sm = shadowMaskChannel(ao, directional);
  for (int i = 0; i < static_cast<int>(unknowns.size()); ++i) {
    LightmapPage& page = *pages[unknowns[static_cast<std::size_t>(i)].page].page;
    const std::size_t texel = unknowns[static_cast<std::size_t>(i)].texel;
    for (int c = 0; c < 3; ++c) {
      page.irradianceOverPi[texel][c] = static_cast<float>(std::max(0.0, value(i, c)));
      page.sampledOverPi[texel][c] = static_cast<float>(std::max(0.0, value(i, 3 + c)));
    }
    if (ao)
      page.ambientOcclusion[texel] =
          static_cast<float>(std::clamp(value(i, kAmbientOcclusionChannel), 0.0, 1.0));
    if (mask)
      for (int c = 0; c < 4; ++c)
        page.shadowMask[texel][c] = static_cast<float>(std::clamp(value(i, sm + c), 0.0, 1.0));
    if (directional) {
      const double level = luminance(glm::dvec3(page.irradianceOverPi[texel]));
      if (!(level > 0.0)) continue;  // no light: r as it was
      glm::dvec3 r;
      for (int c = 0; c < 3; ++c) r[c] = std::clamp(value(i, d + c) / level - 1.0, -1.0, 1.0);
      const double length = glm::length(r);
      page.directional[texel] = glm::vec3(length > 1.0 ? r / length : r);
    }
  }
}

}  // namespace

void stitchSeams(const Scene& scene, const Atlas& atlas, std::vector<PageView>& pages,
                 const PostOptions& options, PostStats& stats) {
  std::vector<std::vector<std::int32_t>> sources(pages.size());
  if (options.dilate)
    for (std::size_t p = 0; p < pages.size(); ++p) sources[p] = dilationSources(pages[p]);
  const std::vector<SeamSample> samples =
      seamSamples(scene, atlas, pages, options.dilate ? &sources : nullptr, stats.seamEdges);

  double covered = 0.0;
  std::size_t coveredCount = 0;
  for (const PageView& view : pages)
    for (std::size_t i = 0; i < view.chart.size(); ++i)
      if (view.chart[i] >= 0) {
        covered += texelLuminance(view, i);
        ++coveredCount;
      }
  const double dark =
      std::max(kDarkFloor, kDarkFraction * (coveredCount ? covered / coveredCount : 0.0));
  measure(samples, pages, dark, stats.seamStepMaxBefore, stats.seamStepMeanBefore);
  if (!options.stitchSeams || samples.empty()) {
    stats.seamStepMaxAfter = stats.seamStepMaxBefore;
    stats.seamStepMeanAfter = stats.seamStepMeanBefore;
    return;
  }

  const double meanLevel = coveredCount ? covered / static_cast<double>(coveredCount) : 1.0;
  const SeamSystem system =
      seamSystem(samples, pages, meanLevel, std::max(dark, kRowLevelFloor * meanLevel));
  const bool ao = !pages.empty() && !pages[0].page->ambientOcclusion.empty();
  const bool directional = !pages.empty() && !pages[0].page->directional.empty();
  const bool mask = !pages.empty() && !pages[0].page->shadowMask.empty();
  const Eigen::MatrixXd value =
      solveSeamSystem(system, bakedValues(pages, system.unknowns, ao, directional, mask));
  storeValues(value, system.unknowns, ao, directional, mask, pages);
  measure(samples, pages, dark, stats.seamStepMaxAfter, stats.seamStepMeanAfter);
}

}  // namespace lightbake::post

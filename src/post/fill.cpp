// Refilling invalid texels and dilating into padding: both only ever copy or average values of
// the texel's own chart, so no light crosses from one chart (or one side of a wall) to another.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/math.h"
#include "post_internal.h"

namespace lightbake::post {

namespace {

// How far one refill pass looks: beyond it, texels wait for the next pass, which also counts
// the texels refilled before it, so a large invalid region fills from its edges inwards in
// bounded time.
constexpr int kRingLimit = 8;

// The values a texel carries, averaged or copied together.
struct TexelValue {
  glm::dvec3 irradiance{0.0}, indirect{0.0};
  double ao = 0.0;
  // LightmapPage::directional weighed by the light map's luminance, as directional.cpp filters
  // it, and that weight's sum.
  glm::dvec3 directional{0.0};
  double directionalWeight = 0.0;
  glm::dvec4 shadowMask{0.0};  // LightmapPage::shadowMask, averaged as the light is
};

void add(TexelValue& sum, const LightmapPage& page, std::size_t i) {
  sum.irradiance += glm::dvec3(page.irradianceOverPi[i]);
  sum.indirect += glm::dvec3(page.sampledOverPi[i]);
  if (!page.ambientOcclusion.empty()) sum.ao += page.ambientOcclusion[i];
  if (!page.directional.empty()) {
    const double w = std::max(0.0, luminance(glm::dvec3(page.irradianceOverPi[i])));
    sum.directional += w * glm::dvec3(page.directional[i]);
    sum.directionalWeight += w;
  }
  if (!page.shadowMask.empty()) sum.shadowMask += glm::dvec4(page.shadowMask[i]);
}

void store(LightmapPage& page, std::size_t i, const TexelValue& value) {
  page.irradianceOverPi[i] = glm::vec3(value.irradiance);
  page.sampledOverPi[i] = glm::vec3(value.indirect);
  if (!page.ambientOcclusion.empty()) page.ambientOcclusion[i] = static_cast<float>(value.ao);
  if (!page.directional.empty())
    page.directional[i] = value.directionalWeight > 0.0
                              ? glm::vec3(value.directional / value.directionalWeight)
                              : glm::vec3(0.0f);
  if (!page.shadowMask.empty()) page.shadowMask[i] = glm::vec4(value.shadowMask);
}

}  // namespace

std::uint64_t refillInvalid(std::vector<PageView>& pages) {
  std::uint64_t refilled = 0;
  for (PageView& view : pages) {
    LightmapPage& page = *view.page;
    const int width = page.width, height = page.height;
    // Texels whose values may be averaged: valid ones, then also those refilled by earlier passes.
    view.known = view.valid;
    std::vector<std::uint8_t>& known = view.known;
    std::vector<std::uint8_t> queued(view.chart.size(), 0);
    std::vector<std::size_t> pending;
    for (std::size_t i = 0; i < view.chart.size(); ++i)
      if (view.chart[i] >= 0 && !view.valid[i]) pending.push_back(i);
    while (!pending.empty()) {
      std::vector<TexelValue> means(pending.size());
      std::vector<std::uint8_t> found(pending.size(), 0);
      // Each pending texel reads only texels known before this pass: any split, same bytes.
      tbb::parallel_for(
          tbb::blocked_range<std::size_t>(0, pending.size(), 64),
          [&](const tbb::blocked_range<std::size_t>& range) {
            for (std::size_t k = range.begin(); k != range.end(); ++k) {
              const std::size_t i = pending[k];
              const int x = static_cast<int>(i % width), y = static_cast<int>(i / width);
              for (int r = 1; r <= kRingLimit && !found[k]; ++r) {
                TexelValue sum;
                int count = 0;
                for (int dy = -r; dy <= r; ++dy) {
                  const int yy = y + dy;
                  if (yy < 0 || yy >= height) continue;
                  const int step = (dy == -r || dy == r) ? 1 : 2 * r;  // the ring's border only
                  for (int dx = -r; dx <= r; dx += step) {
                    const int xx = x + dx;
                    if (xx < 0 || xx >= width) continue;
                    const std::size_t j = static_cast<std::size_t>(yy) * width + xx;
                    if (!known[j] || view.chart[j] != view.chart[i]) continue;
                    add(sum, page, j);
                    ++count;
                  }
                }
                if (count > 0) {
                  means[k] = sum;
                  means[k].ao /= count;
                  means[k].irradiance /= count;
                  means[k].indirect /= count;
                  means[k].shadowMask /= count;
                  found[k] = 1;
                }
              }
            }
          });
      std::vector<std::size_t> refilledNow;
      for (std::size_t k = 0; k < pending.size(); ++k)
        if (found[k]) {
          store(page, pending[k], means[k]);
          known[pending[k]] = 1;
          refilledNow.push_back(pending[k]);
        }
      refilled += refilledNow.size();
      // Only texels within reach of one just refilled can find something new next pass: the
      // inside of a large invalid region is not searched again and again for nothing. A chart
      // without a single valid texel keeps its values as baked.
      std::vector<std::size_t> next;
      for (std::size_t j : refilledNow) {
        const int x = static_cast<int>(j % width), y = static_cast<int>(j / width);
        for (int yy = std::max(0, y - kRingLimit); yy <= std::min(height - 1, y + kRingLimit); ++yy)
          for (int xx = std::max(0, x - kRingLimit); xx <= std::min(width - 1, x + kRingLimit);
               ++xx) {
            const std::size_t i = static_cast<std::size_t>(yy) * width + xx;
            if (view.chart[i] < 0 || known[i] || queued[i]) continue;
            queued[i] = 1;
            next.push_back(i);
          }
      }
      for (std::size_t i : next) queued[i] = 0;
      std::sort(next.begin(), next.end());
      pending.swap(next);
    }
  }
  return refilled;
}

namespace {

// Corners of triangles meet where they round to one point of a grid this fraction of the scene's
// size (its bounding box diagonal), across instances: a part placed on another touches it. At
// least kMinCornerCellMetres, for a scene of one point.
constexpr double kCornerCellFraction = 1e-6;
constexpr double kMinCornerCellMetres = 1e-12;
// A borrowed texel's face may not be folded back onto the orphan's (more than 120 degrees
// between their normals: the other side of a two-sided sheet has other light); faces within 60
// degrees count as turned the same way, and the light on a face is most like theirs.
constexpr float kFoldCos = -0.5f, kSameFacingCos = 0.5f;

// The charts with texels that have no value yet and none that has one: those refillInvalid
// could not reach. `hasKnown` gets the charts with at least one known texel.
std::vector<std::uint8_t> orphanCharts(const Atlas& atlas, const std::vector<PageView>& pages,
                                       std::vector<std::uint8_t>& hasKnown) {
  const std::size_t chartCount = atlas.charts.charts.size();
  hasKnown.assign(chartCount, 0);
  std::vector<std::uint8_t> hasUnknown(chartCount, 0);
  for (const PageView& view : pages)
    for (std::size_t i = 0; i < view.chart.size(); ++i) {
      const std::int32_t c = view.chart[i];
      if (c < 0 || static_cast<std::size_t>(c) >= chartCount) continue;
      (view.known.size() == view.chart.size() && view.known[i]
           ? hasKnown
           : hasUnknown)[static_cast<std::size_t>(c)] = 1;
    }
  std::vector<std::uint8_t> orphan(chartCount, 0);
  for (std::size_t c = 0; c < chartCount; ++c) orphan[c] = hasUnknown[c] && !hasKnown[c];
  return orphan;
}

// Groups of orphan charts that touch each other (a corner at the same place), each orphan's
// group in `group`; per group, the charts with known texels that it touches, ascending.
std::vector<std::vector<std::int32_t>> sourcesOfOrphanGroups(
    const Scene& scene, const Atlas& atlas, const std::vector<std::uint8_t>& orphan,
    const std::vector<std::uint8_t>& hasKnown, std::vector<std::int32_t>& group) {
  const std::size_t chartCount = orphan.size();
  // Triangles by corner position, and orphan triangles by chart.
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const glm::vec3& p : scene.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const double cell = std::max(kCornerCellFraction * static_cast<double>(glm::length(hi - lo)),
                               kMinCornerCellMetres);
  auto corner = [&](std::uint32_t t, int k) {
    const glm::dvec3 q = glm::dvec3(scene.positions[scene.triangles[t][k]]) / cell;
    return std::array<long long, 3>{std::llround(q.x), std::llround(q.y), std::llround(q.z)};
  };
  std::map<std::array<long long, 3>, std::vector<std::uint32_t>> trianglesAt;
  std::vector<std::vector<std::uint32_t>> trianglesOf(chartCount);
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    const std::int32_t c = atlas.charts.chartOfTriangle[t];
    if (scene.triangleDegenerate[t] || c < 0) continue;
    if (orphan[static_cast<std::size_t>(c)]) trianglesOf[static_cast<std::size_t>(c)].push_back(t);
    for (int k = 0; k < 3; ++k) trianglesAt[corner(t, k)].push_back(t);
  }

  group.assign(chartCount, -1);
  std::vector<std::vector<std::int32_t>> sourcesOf;
  for (std::size_t start = 0; start < chartCount; ++start) {
    if (!orphan[start] || group[start] >= 0) continue;
    const auto g = static_cast<std::int32_t>(sourcesOf.size());
    std::vector<std::int32_t> sources;
    std::vector<std::size_t> stack{start};
    group[start] = g;
    while (!stack.empty()) {
      const std::size_t c = stack.back();
      stack.pop_back();
      for (std::uint32_t t : trianglesOf[c])
        for (int k = 0; k < 3; ++k)
          for (std::uint32_t u : trianglesAt[corner(t, k)]) {
            const auto d = static_cast<std::size_t>(atlas.charts.chartOfTriangle[u]);
            if (orphan[d]) {
              if (group[d] < 0) group[d] = g, stack.push_back(d);
            } else if (hasKnown[d]) {
              sources.push_back(static_cast<std::int32_t>(d));
            }
          }
    }
    std::sort(sources.begin(), sources.end());
    sources.erase(std::unique(sources.begin(), sources.end()), sources.end());
    sourcesOf.push_back(std::move(sources));
  }
  return sourcesOf;
}

// A texel of one page.
struct KnownTexel {
  std::uint32_t page, texel;
};

// The known texels of every chart that some group borrows from (empty for the others), in page
// and texel order.
std::vector<std::vector<KnownTexel>> knownTexelsOfSources(
    const std::vector<PageView>& pages, const std::vector<std::vector<std::int32_t>>& sourcesOf,
    std::size_t chartCount) {
  std::vector<std::vector<KnownTexel>> knownOf(chartCount);
  std::vector<std::uint8_t> isSource(chartCount, 0);
  for (const auto& sources : sourcesOf)
    for (std::int32_t c : sources) isSource[static_cast<std::size_t>(c)] = 1;
  for (std::uint32_t p = 0; p < pages.size(); ++p) {
    const PageView& view = pages[p];
    for (std::uint32_t i = 0; i < view.chart.size(); ++i)
      if (view.chart[i] >= 0 && isSource[static_cast<std::size_t>(view.chart[i])] && view.known[i])
        knownOf[static_cast<std::size_t>(view.chart[i])].push_back({p, i});
  }
  return knownOf;
}

}  // namespace

std::uint64_t borrowFromNeighbours(const Scene& scene, const Atlas& atlas,
                                   std::vector<PageView>& pages) {
  std::vector<std::uint8_t> hasKnown;
  const std::vector<std::uint8_t> orphan = orphanCharts(atlas, pages, hasKnown);
  if (std::find(orphan.begin(), orphan.end(), 1) == orphan.end()) return 0;
  std::vector<std::int32_t> group;
  const std::vector<std::vector<std::int32_t>> sourcesOf =
      sourcesOfOrphanGroups(scene, atlas, orphan, hasKnown, group);
  const std::vector<std::vector<KnownTexel>> knownOf =
      knownTexelsOfSources(pages, sourcesOf, orphan.size());

  // Each orphan texel copies the nearest known texel of its group's sources that faces about the
  // same way, else the nearest of any not folded back. Reads known texels only and writes
  // orphans only: the order does not matter.
  std::uint64_t borrowed = 0;
  for (PageView& view : pages)
    for (std::size_t i = 0; i < view.chart.size(); ++i) {
      const std::int32_t c = view.chart[i];
      if (c < 0 || !orphan[static_cast<std::size_t>(c)]) continue;
      const glm::vec3 at = view.samples->position[i];
      const glm::vec3 facing = view.samples->geometricNormal[i];
      float best[2] = {std::numeric_limits<float>::infinity(),
                       std::numeric_limits<float>::infinity()};
      const KnownTexel* nearest[2] = {nullptr, nullptr};  // same facing, any not folded back
      for (std::int32_t s : sourcesOf[static_cast<std::size_t>(group[static_cast<std::size_t>(c)])])
        for (const KnownTexel& k : knownOf[static_cast<std::size_t>(s)]) {
          const TexelSamples& ks = *pages[k.page].samples;
          const float cosine = glm::dot(ks.geometricNormal[k.texel], facing);
          if (cosine < kFoldCos) continue;
          const glm::vec3 d = ks.position[k.texel] - at;
          const float distance = glm::dot(d, d);
          const int tier = cosine >= kSameFacingCos ? 0 : 1;
          if (distance < best[tier]) best[tier] = distance, nearest[tier] = &k;  // ties: first
        }
      const KnownTexel* from = nearest[0] ? nearest[0] : nearest[1];
      if (!from) continue;
      const LightmapPage& source = *pages[from->page].page;
      LightmapPage& page = *view.page;
      page.irradianceOverPi[i] = source.irradianceOverPi[from->texel];
      page.sampledOverPi[i] = source.sampledOverPi[from->texel];
      if (!page.ambientOcclusion.empty() && !source.ambientOcclusion.empty())
        page.ambientOcclusion[i] = source.ambientOcclusion[from->texel];
      if (!page.directional.empty() && !source.directional.empty())
        page.directional[i] = source.directional[from->texel];
      if (!page.shadowMask.empty() && !source.shadowMask.empty())
        page.shadowMask[i] = source.shadowMask[from->texel];
      ++borrowed;
    }
  // Marked known only now: an orphan never copies another orphan's borrowed value.
  for (PageView& view : pages)
    for (std::size_t i = 0; i < view.chart.size(); ++i)
      if (view.chart[i] >= 0 && orphan[static_cast<std::size_t>(view.chart[i])] && !view.known[i])
        view.known[i] = 1;  // whether borrowed or kept as baked: nothing better to give it
  return borrowed;
}

std::vector<std::int32_t> dilationSources(const PageView& view) {
  const int width = view.page->width, height = view.page->height;
  const std::size_t n = view.chart.size();
  std::vector<std::int32_t> source(n, -1);
  std::vector<int> layer(n, -1);  // BFS ring at which the texel got its source
  std::vector<std::size_t> frontier;
  for (std::size_t i = 0; i < n; ++i)
    if (view.chart[i] >= 0) {
      source[i] = static_cast<std::int32_t>(i);
      layer[i] = 0;
      frontier.push_back(i);
    }
  // Neighbours in tie-break order: the four sharing an edge first (nearer), then diagonals.
  static constexpr int kDx[8] = {-1, 1, 0, 0, -1, 1, -1, 1};
  static constexpr int kDy[8] = {0, 0, -1, 1, -1, -1, 1, 1};
  for (int ring = 1; !frontier.empty(); ++ring) {
    std::vector<std::size_t> next;
    for (std::size_t i : frontier) {
      const int x = static_cast<int>(i % width), y = static_cast<int>(i / width);
      for (int k = 0; k < 8; ++k) {
        const int xx = x + kDx[k], yy = y + kDy[k];
        if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
        const std::size_t j = static_cast<std::size_t>(yy) * width + xx;
        if (layer[j] >= 0) continue;
        layer[j] = ring;
        next.push_back(j);
      }
    }
    // Which neighbour a texel copies must not depend on the order the frontier was visited in.
    for (std::size_t j : next) {
      const int x = static_cast<int>(j % width), y = static_cast<int>(j / width);
      for (int k = 0; k < 8; ++k) {
        const int xx = x + kDx[k], yy = y + kDy[k];
        if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
        const std::size_t i = static_cast<std::size_t>(yy) * width + xx;
        if (layer[i] >= 0 && layer[i] < ring) {
          source[j] = source[i];
          break;
        }
      }
    }
    frontier.swap(next);
  }
  return source;
}

std::uint64_t dilate(std::vector<PageView>& pages) {
  std::uint64_t dilated = 0;
  for (PageView& view : pages) {
    LightmapPage& page = *view.page;
    const std::vector<std::int32_t> source = dilationSources(view);
    for (std::size_t j = 0; j < source.size(); ++j) {
      if (view.chart[j] >= 0 || source[j] < 0) continue;
      const auto i = static_cast<std::size_t>(source[j]);
      page.irradianceOverPi[j] = page.irradianceOverPi[i];
      page.sampledOverPi[j] = page.sampledOverPi[i];
      if (!page.ambientOcclusion.empty()) page.ambientOcclusion[j] = page.ambientOcclusion[i];
      if (!page.directional.empty()) page.directional[j] = page.directional[i];
      if (!page.shadowMask.empty()) page.shadowMask[j] = page.shadowMask[i];
      ++dilated;
    }
  }
  return dilated;
}

}  // namespace lightbake::post

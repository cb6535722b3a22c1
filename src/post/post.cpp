#include <lightbake/post.h>

#include <cmath>

#include <fmt/format.h>

#include <lightbake/error.h>

#include "core/check.h"
#include "core/disjoint_sets.h"
#include "post_internal.h"

namespace lightbake {

PostStats cleanLightmaps(const Scene& scene, const Atlas& atlas, BakeResult& baked,
                         const PostOptions& options) {
  if (!(options.backfaceTolerance >= 0.0f && options.backfaceTolerance <= 1.0f))
    throw OptionsError("PostOptions::backfaceTolerance",
                       fmt::format("PostOptions::backfaceTolerance {} is not between 0 and 1",
                                   options.backfaceTolerance));
  LB_CHECK(baked.samples.size() == baked.pages.size() && atlas.pages.size() == baked.pages.size())
      << "the bake result does not match the atlas it is cleaned with";
  PostStats stats;
  auto step = [&](const char* name) {
    if (options.progress) options.progress(name);
  };
  step("validity");
  std::vector<post::PageView> pages =
      post::pageViews(atlas, baked, options.backfaceTolerance, stats.invalidTexels);
  for (post::PageView& view : pages) view.region = post::linkedRegions(*view.page, view.chart);
  // The denoiser reads valid texels only; the refill then fills the invalid ones from their
  // filtered neighbours, so a refilled texel is no noisier than the texels around it.
  if (options.denoise) {
    step("denoise");
    post::denoiseIndirect(pages, atlas);
    // Directional light maps: filtered by the filtered light map's edges.
    post::filterDirectional(pages);
  }
  step("refill");
  stats.refilledTexels = post::refillInvalid(pages);
  // A chart without a single valid texel (a small part sunk into others, a face with flipped
  // normals) would keep its baked values, black or nearly; it takes the nearest valid texels of
  // the charts it touches instead.
  stats.borrowedTexels = post::borrowFromNeighbours(scene, atlas, pages);
  // Stitching sees padding texels as the chart texels dilation copies into them, and changes
  // only chart texels, so dilating afterwards keeps the seams it closed closed.
  step("stitch");
  post::stitchSeams(scene, atlas, pages, options, stats);
  if (options.dilate) {
    step("dilate");
    stats.dilatedTexels = post::dilate(pages);
  }
  for (post::PageView& view : pages) view.page->valid = view.valid;
  return stats;
}

}  // namespace lightbake

namespace lightbake::post {

std::vector<PageView> pageViews(const Atlas& atlas, BakeResult& baked, float backfaceTolerance,
                                std::uint64_t& invalidTexels) {
  std::vector<PageView> pages(baked.pages.size());
  for (std::size_t p = 0; p < pages.size(); ++p) {
    PageView& view = pages[p];
    view.page = &baked.pages[p];
    view.samples = &baked.samples[p];
    const std::size_t n = view.samples->triangle.size();
    view.chart.assign(n, -1);
    view.valid.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::int32_t t = view.samples->triangle[i];
      if (t < 0) continue;
      view.chart[i] = atlas.charts.chartOfTriangle[static_cast<std::size_t>(t)];
      // A value that is not finite (a bug upstream, or a broken input) is refilled too rather
      // than spread or written out. So is a texel whose shading normal points behind its face:
      // the raster mirrors such normals to the front, so this only catches samples that did
      // not come from it, whose paths would all have left below the surface.
      const glm::vec3 v = view.page->irradianceOverPi[i];
      // Back faces seen across an open gap do not make a texel inside anything (bake.h).
      const bool open = view.page->open.size() == n && view.page->open[i] != 0;
      const bool inside =
          (view.page->backfaceFraction[i] > backfaceTolerance && !open) ||
          !std::isfinite(v.r + v.g + v.b) ||
          !(glm::dot(view.samples->normal[i], view.samples->geometricNormal[i]) > 0.0f);
      view.valid[i] = inside ? 0 : 1;
      invalidTexels += inside ? 1 : 0;
    }
  }
  return pages;
}

namespace {

// LightmapPage::links' bits (bake.h): the texel to the right, the texel below.
constexpr std::uint8_t kLinkRight = 1, kLinkBelow = 2;

}  // namespace

std::vector<std::int32_t> linkedRegions(const LightmapPage& page,
                                        const std::vector<std::int32_t>& chart) {
  const std::size_t n = chart.size();
  DisjointSets sets(n);
  const auto width = static_cast<std::size_t>(page.width);
  const bool linked = page.links.size() == n;
  for (std::size_t i = 0; i < n; ++i) {
    if (chart[i] < 0) continue;
    const std::size_t x = i % width;
    const bool right = x + 1 < width && chart[i + 1] == chart[i];
    const bool below = i + width < n && chart[i + width] == chart[i];
    if (right && (!linked || (page.links[i] & kLinkRight)))
      sets.unite(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i + 1));
    if (below && (!linked || (page.links[i] & kLinkBelow)))
      sets.unite(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i + width));
  }
  std::vector<std::int32_t> region(n, -1);
  for (std::size_t i = 0; i < n; ++i)
    if (chart[i] >= 0)
      region[i] = static_cast<std::int32_t>(sets.find(static_cast<std::uint32_t>(i)));
  return region;
}

}  // namespace lightbake::post

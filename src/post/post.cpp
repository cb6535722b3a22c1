#include <lightbake/post.h>

#include <lightbake/error.h>

#include "post_internal.h"

namespace lightbake {

PostStats cleanLightmaps(const Scene& scene, const Atlas& atlas, BakeResult& baked,
                         const PostOptions& options) {
  if (!(options.backfaceTolerance >= 0.0f && options.backfaceTolerance <= 1.0f))
    throw Error("post: the back-face tolerance must be between 0 and 1");
  if (baked.samples.size() != baked.pages.size() || atlas.pages.size() != baked.pages.size())
    throw Error("post: the bake result does not match the atlas it is cleaned with");
  PostStats stats;
  std::vector<post::PageView> pages(baked.pages.size());
  for (std::size_t p = 0; p < pages.size(); ++p) {
    post::PageView& view = pages[p];
    view.page = &baked.pages[p];
    view.samples = &baked.samples[p];
    const std::size_t n = view.samples->triangle.size();
    view.chart.assign(n, -1);
    view.valid.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::int32_t t = view.samples->triangle[i];
      if (t < 0) continue;
      view.chart[i] = atlas.charts.chartOfTriangle[static_cast<std::size_t>(t)];
      const bool inside = view.page->backfaceFraction[i] > options.backfaceTolerance;
      view.valid[i] = inside ? 0 : 1;
      stats.invalidTexels += inside ? 1 : 0;
    }
  }
  stats.refilledTexels = post::refillInvalid(pages);
  if (options.denoise) post::denoiseIndirect(pages, atlas);
  // Stitching sees padding texels as the chart texels dilation copies into them, and changes
  // only chart texels, so dilating afterwards keeps the seams it closed closed.
  post::stitchSeams(scene, atlas, pages, options, stats);
  if (options.dilate) stats.dilatedTexels = post::dilate(pages);
  for (post::PageView& view : pages) view.page->valid = view.valid;
  return stats;
}

}  // namespace lightbake

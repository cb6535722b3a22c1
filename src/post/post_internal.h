// The steps of cleanLightmaps, each in a file of its own.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/post.h>

namespace lightbake::post {

// One page with what the steps need per texel.
struct PageView {
  LightmapPage* page = nullptr;
  const TexelSamples* samples = nullptr;
  std::vector<std::int32_t> chart;  // chart of the texel's triangle; -1 where uncovered
  std::vector<std::uint8_t> valid;  // covered and not inside geometry
  // Texels joined by LightmapPage::links, one label per connected set (its lowest texel index);
  // -1 where uncovered. Within a chart, but split where geometry stands between texels.
  std::vector<std::int32_t> region;
  // Covered texels holding a trusted value: valid, or refilled (set by refillInvalid and
  // borrowFromNeighbours; empty before).
  std::vector<std::uint8_t> known;
};

// The views of every page of `baked`, validity judged with `backfaceTolerance` (and non-finite
// values, and shading normals behind their face, invalid too); counts the invalid texels.
std::vector<PageView> pageViews(const Atlas& atlas, BakeResult& baked, float backfaceTolerance,
                                std::uint64_t& invalidTexels);

// The connected sets of texels that LightmapPage::links join (PageView::region). Without links
// (a page not from bake) every chart is one region.
std::vector<std::int32_t> linkedRegions(const LightmapPage& page,
                                        const std::vector<std::int32_t>& chart);

// Invalid covered texels of each chart take values from valid texels of the same chart.
std::uint64_t refillInvalid(std::vector<PageView>& pages);

// Texels of charts that refillInvalid could not reach (no valid texel in the chart) take the
// value of the nearest (in world space) known texel of the charts whose triangles have a corner
// where theirs have one (any instance), through other such charts, preferring faces turned the
// same way and never faces folded back onto theirs.
// Returns the texels so filled; the rest keep their baked values.
std::uint64_t borrowFromNeighbours(const Scene& scene, const Atlas& atlas,
                                   std::vector<PageView>& pages);

// Edge-aware filter of sampledOverPi over valid texels, guided by position, normal and chart;
// irradianceOverPi keeps its exact part and takes the filtered sampled part (the noisy light:
// bounces, emitters, sky, soft shadows; "indirect" in the looser sense of the issue).
void denoiseIndirect(std::vector<PageView>& pages, const Atlas& atlas);

// Filters each page's LightmapPage::directional (when it has one) over its valid texels with
// the light map's edges (directional.cpp).
void filterDirectional(std::vector<PageView>& pages);

// Measures the steps between bilinear lookups from the two sides of edges shared by two charts
// (seeing padding texels as what dilation will copy into them when options.dilate) and, when
// options.stitchSeams, makes them agree; fills the stats' seam figures.
void stitchSeams(const Scene& scene, const Atlas& atlas, std::vector<PageView>& pages,
                 const PostOptions& options, PostStats& stats);

// Fills texels no chart covers from the nearest valid texel of the chart beside them.
std::uint64_t dilate(std::vector<PageView>& pages);

// For every texel of a page, the covered texel whose value dilation gives it: itself when
// covered, else the nearest covered texel by 8-connected rings (ties: the first of the
// neighbours left, right, below, above, then the diagonals); -1 on a page with nothing covered.
// Seam stitching uses it to see padding texels as the covered texels they will copy.
std::vector<std::int32_t> dilationSources(const PageView& view);

}  // namespace lightbake::post

// Atlas packing: charts (unwrap.h, in texels) placed into pages, the light-map textures, so that
// no two charts come closer than a gutter (bilinear filtering never bleeds between them) and no
// page exceeds the sizes an engine accepts.
//
// Contract:
// - Sizes are in texels; densities in texels per metre (UnwrapOptions::texelsPerUnit, which
//   unwrap stamps on its Charts). Pages are at most PackOptions::maxSize a side (with pow2, the
//   largest power of two within it), and at most PackOptions::maxPages of them.
// - pack takes the charts by value (it splits and turns them) and returns a self-contained Atlas;
//   nothing is kept between calls, and results do not depend on the thread count.
// - Throws OptionsError (error.h), naming the PackOptions field, for options that cannot make a
//   page; PagesExceededError when the charts need more than maxPages pages; Error for bad input
//   (atlasFromLightmapUVs). Messages name options by their field ("PackOptions::maxPages",
//   "UnwrapOptions::texelsPerUnit"), so that a front end can say them in its own words.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <lightbake/error.h>
#include <lightbake/unwrap.h>

namespace lightbake {

// Light-map UVs to add as TEXCOORD_1: one UV per triangle corner, in [0,1] of the page the
// triangle lies on. Corners of one source vertex that carry different UVs (a chart border) make
// export duplicate that vertex, and only there.
struct LightmapUVs {
  std::vector<glm::vec2> cornerUVs;        // 3 per Scene triangle
  std::vector<std::int32_t> trianglePage;  // per Scene triangle; empty: everything on page 0
};

struct PackOptions {
  int maxSize = 2048;  // largest page side, texels
  bool pow2 = true;    // page sides are powers of two
  int padding = 2;     // empty texels between the conservative footprints of two charts
  int maxPages = 16;   // more pages than this is an error that names a density that would fit
  bool rotate = true;  // try charts turned by 90 degrees
  // The last page (the only one of a small scene) is sized to what it holds: the smallest
  // rectangle (with pow2, of power-of-two sides) its charts pack into, no more elongated than
  // maxAspect : 1 (at least 1).
  float maxAspect = 2.0f;
};

struct PageSize {
  int width = 0, height = 0;
};

// Where one chart landed. `uvs` of the chart, in texels, map to page texels as
// page = offset + (rotated ? (v, w - u) : (u, v)), with w the chart's width.
struct ChartPlacement {
  int page = 0;
  glm::ivec2 offset{0};
  bool rotated = false;
};

struct Atlas {
  std::vector<PageSize> pages;
  Charts charts;  // the charts as packed (large ones split to fit a page; rotated to fit best)
  std::vector<ChartPlacement> placements;  // one per chart
  // Final light-map UVs in [0,1] of each triangle's page, ready for export. Degenerate
  // triangles get a UV inside a neighbouring chart.
  LightmapUVs uvs;
  std::vector<std::string> warnings;
};

// Thrown when the charts need more than PackOptions::maxPages pages. The message is `problem`
// (naming the scene's file, the pages and the density) and what to change. `texelsPerUnit`:
// - from unwrapAndPack, a density at which unwrap + pack were run and fit, so that a rerun at it
//   succeeds; 0 when none of the tries fit;
// - from pack, which cannot unwrap, only where such a search starts: the density at which the
//   charts' area would fill about half the pages (not verified).
class PagesExceededError : public Error {
 public:
  PagesExceededError(const std::string& message, std::string problem, float texelsPerUnit)
      : Error(message), problem(std::move(problem)), texelsPerUnit(texelsPerUnit) {}
  std::string problem;
  float texelsPerUnit;
};

// Checks `options` as pack will: throws OptionsError naming the field (PackOptions::padding,
// PackOptions::maxSize, PackOptions::maxPages) and what would work when they cannot make a
// page; appends to `warnings`
// (when given) what a user may not expect, such as a maxSize that is not a power of two
// shrinking the pages. Messages name options as "PackOptions::field value", so that a front end
// can replace them with its own names.
void checkPackOptions(const PackOptions& options, std::vector<std::string>* warnings = nullptr);

// Packs `charts` (moved in: large charts are split, each chart is turned to its minimum-area
// bounding rectangle). Throws PagesExceededError when more than options.maxPages pages would be
// needed, OptionsError for options checkPackOptions refuses.
Atlas pack(const Scene& scene, Charts charts, const PackOptions& options = {});

// unwrap then pack, with one fallback for a density that needs too many pages: when the charts
// need more than options.maxPages pages, throws PagesExceededError whose texelsPerUnit is a
// density at which unwrap + pack do fit (so a rerun at it succeeds), or 0 when none was found.
// Errors name the scene's file. `seconds`, when given, gets the time each step took.
struct UnwrapAndPackSeconds {
  double unwrap = 0.0, pack = 0.0;
};
Atlas unwrapAndPack(const Scene& scene, const UnwrapOptions& unwrapOptions,
                    const PackOptions& packOptions, UnwrapAndPackSeconds* seconds = nullptr);

// The texels that the charts of `scene` cover at `texelsPerUnit` at the least (their area before
// padding, splits and gaps), from its triangles before any unwrap: what a density asks of the
// pages and of the bake's memory. unwrapAndPack refuses, before unwrapping, a density at which
// this is more than the pages hold (PagesExceededError, with a density that fits).
double chartTexelsAtLeast(const Scene& scene, float texelsPerUnit);

// The density `lightbake bake` and `unwrap` take unless told (--texels-per-unit auto):
// kDefaultTexelsPerUnit, or more for a small scene, so that its surfaces (area x texelScale^2 of
// the instances that get light maps) cover at least kDefaultLeastTexels texels (or a quarter of
// what `pack`'s pages hold, when that is less). A level keeps
// 16 texels a metre; a 0.55 m Cornell box gets about 250, where 16 left 9 texels across a wall
// and a light-map render 13% from the path-traced truth (1.6% at 250: bench/end_to_end.py).
inline constexpr float kDefaultTexelsPerUnit = 16.0f;
inline constexpr double kDefaultLeastTexels = 131072.0;  // a 512 x 256 page's worth
float defaultTexelsPerUnit(const Scene& scene, const PackOptions& pack = {});

struct AtlasStats;  // below

// An atlas from the light-map UVs the scene already has (TEXCOORD_1), baked as they are: pages
// from the primitives' extras.lightbake.lightmapPage, sized as their lightmapPageSize records
// (lightbake's export writes both) or else square with `texelsPerUnit` texels per metre
// (options.pow2 and options.maxSize respected). Charts are the islands of triangles joined by
// edges with the same positions and UVs. Throws Error when a primitive lacks TEXCOORD_1 or a UV
// lies outside [0,1], OptionsError (UnwrapOptions::texelsPerUnit) when texelsPerUnit is not
// positive. The atlas is measured (measureAtlas, at options.padding): UVs whose charts overlap or
// come closer than options.padding are baked all the same, with a warning in Atlas::warnings, and
// `stats`, when given, gets the measurement so that the caller need not measure again.
Atlas atlasFromLightmapUVs(const Scene& scene, float texelsPerUnit, const PackOptions& options,
                           AtlasStats* stats = nullptr);

// The figures the project tracks for an atlas, measured on the final UVs (not taken from the
// packer's own bookkeeping).
struct AtlasStats {
  std::size_t charts = 0, pages = 0;
  long long pageTexels = 0;
  double utilization = 0.0;  // chart UV area / page area
  double densityMean = 0.0;  // texels per metre (at texelScale 1), area-weighted
  double densityCV = 0.0;    // coefficient of variation of the density, area-weighted
  double stretchMean = 0.0;  // sigma_max / sigma_min, area-weighted
  double stretchMax = 0.0;
  double seamLengthRatio =
      0.0;  // length of interior edges that are chart borders / all interior edges
  long long overlappingTexels = 0;  // texels covered by two charts
  long long paddingViolations = 0;  // texels of a chart within the padding of another chart
  long long uvsOutside = 0;         // corner UVs outside [0,1]
  long long degenerateUVs = 0;      // triangles with area whose final UVs have none, not hidden
  // Triangles with area but no texels, left out of density and stretch: hidden ones
  // (Scene::triangleHidden) and those whose UVs have no area; their area in square metres.
  long long hiddenTriangles = 0;
  double hiddenArea = 0.0;
  std::size_t degenerateTriangles = 0;
};

AtlasStats measureAtlas(const Scene& scene, const Atlas& atlas, int padding);

}  // namespace lightbake

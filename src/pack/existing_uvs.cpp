// An atlas from light-map UVs the scene already has (TEXCOORD_1): an engine's own unwrap, or
// lightbake's from an earlier run, baked as it is.
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include <lightbake/error.h>
#include <lightbake/pack.h>

#include "geometry/uv_islands.h"

namespace lightbake {

namespace {

// Light-map UVs within [kUvLowest, kUvHighest] are taken as float rounding of UVs on the page's
// side (and clamped to [0,1]); further out they belong to no page.
constexpr float kUvLowest = -1e-4f;
constexpr float kUvHighest = 1.0001f;
// The side of a page with no recorded size and no chart area, in texels (the smallest page
// PackOptions::maxSize allows).
constexpr int kSmallestPageSide = 8;

int nextPowerOfTwo(int v) {
  int p = 1;
  while (p < v) p *= 2;
  return p;
}

// The corner UVs (clamped to [0,1]) and page of every triangle, and the pages: their count from
// the instances, their size as recorded, or else from the density.
void pagesFromUVs(const Scene& scene, float texelsPerUnit, const PackOptions& options,
                  Atlas& atlas) {
  const std::string& file = scene.sourcePath;
  int pageCount = 1;
  for (const PrimitiveInstance& inst : scene.instances)
    pageCount = std::max(pageCount, inst.lightmapPage + 1);
  if (pageCount > options.maxPages)
    throw Error(
        fmt::format("{}: the light-map UVs use {} pages, more than PackOptions::maxPages {}", file,
                    pageCount, options.maxPages));
  std::vector<glm::ivec2> recorded(static_cast<std::size_t>(pageCount), glm::ivec2(0));
  std::vector<double> texelArea(static_cast<std::size_t>(pageCount), 0.0),
      uvArea(static_cast<std::size_t>(pageCount), 0.0);
  for (std::uint32_t i = 0; i < scene.instances.size(); ++i) {
    const PrimitiveInstance& inst = scene.instances[i];
    const auto page = static_cast<std::size_t>(inst.lightmapPage);
    if (inst.lightmapPageSize != glm::ivec2(0)) {
      if (recorded[page] != glm::ivec2(0) && recorded[page] != inst.lightmapPageSize)
        throw Error(fmt::format("{}: primitives of light-map page {} record different page sizes",
                                file, page));
      recorded[page] = inst.lightmapPageSize;
    }
    const double density = static_cast<double>(texelsPerUnit) * inst.texelScale;
    for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
      atlas.uvs.trianglePage[t] = inst.lightmapPage;
      const glm::uvec3 v = scene.triangles[t];
      const glm::vec2 uv[3] = {scene.texcoords1[v.x], scene.texcoords1[v.y], scene.texcoords1[v.z]};
      for (int k = 0; k < 3; ++k) {
        atlas.uvs.cornerUVs[3 * t + k] = uv[k];
        if (!(uv[k].x >= kUvLowest && uv[k].x <= kUvHighest && uv[k].y >= kUvLowest &&
              uv[k].y <= kUvHighest))
          throw Error(fmt::format(
              "{}: light-map UV ({}, {}) of \"{}\" (mesh {}, primitive {}) lies outside [0,1]; "
              "baking the scene's own light-map UVs needs TEXCOORD_1 inside its page",
              file, uv[k].x, uv[k].y, inst.name, inst.mesh, inst.primitive));
        atlas.uvs.cornerUVs[3 * t + k] = glm::clamp(uv[k], glm::vec2(0.0f), glm::vec2(1.0f));
      }
      if (scene.triangleDegenerate[t]) continue;
      const glm::vec3 p0 = scene.positions[v.x], p1 = scene.positions[v.y],
                      p2 = scene.positions[v.z];
      texelArea[page] += 0.5 * glm::length(glm::cross(p1 - p0, p2 - p0)) * density * density;
      const glm::vec2 e1 = uv[1] - uv[0], e2 = uv[2] - uv[0];
      uvArea[page] +=
          0.5 * std::abs(static_cast<double>(e1.x) * e2.y - static_cast<double>(e1.y) * e2.x);
    }
  }
  for (std::size_t p = 0; p < recorded.size(); ++p) {
    glm::ivec2 size = recorded[p];
    if (size == glm::ivec2(0)) {
      // Square, with as many texels per metre as asked: side^2 x uvArea = texelArea.
      int side = uvArea[p] > 0 ? static_cast<int>(std::ceil(std::sqrt(texelArea[p] / uvArea[p])))
                               : kSmallestPageSide;
      side = std::max(side, kSmallestPageSide);
      if (options.pow2) side = nextPowerOfTwo(side);
      if (side > options.maxSize) {
        atlas.warnings.push_back(
            fmt::format("light-map page {} would need {} texels a side at this density; capped at "
                        "PackOptions::maxSize {}",
                        p, side, options.maxSize));
        side = options.maxSize;
      }
      size = glm::ivec2(side);
    } else if (size.x > options.maxSize || size.y > options.maxSize) {
      // A recorded size is the file's word, as untrusted as any other: held to the same limit
      // as the pages lightbake packs itself.
      throw Error(fmt::format(
          "{}: light-map page {} records a size of {}x{} texels (extras.lightbake."
          "lightmapPageSize), larger than PackOptions::maxSize {}; raise PackOptions::maxSize "
          "to bake it at that size, or unwrap anew (without atlasFromLightmapUVs)",
          file, p, size.x, size.y, options.maxSize));
    }
    atlas.pages.push_back(PageSize{size.x, size.y});
  }
}

// The charts: triangles joined by shared edges (same positions, same UVs) within an instance,
// each in texels of its page, relative to the texel its lowest corner lies in.
void chartsFromUVs(const Scene& scene, Atlas& atlas) {
  const std::size_t triangleCount = scene.triangles.size();
  const std::vector<std::uint32_t> island = uvIslands(scene, scene.texcoords1, IslandLink::Edge);
  atlas.charts.chartOfTriangle.assign(triangleCount, -1);
  std::vector<std::int32_t> chartOfIsland(triangleCount, -1);
  for (std::uint32_t t = 0; t < triangleCount; ++t) {
    if (scene.triangleDegenerate[t]) continue;
    std::int32_t& chart = chartOfIsland[island[t]];
    if (chart < 0) {
      chart = static_cast<std::int32_t>(atlas.charts.charts.size());
      Chart c;
      c.instance = scene.triangleInstance[t];
      atlas.charts.charts.push_back(c);
    }
    atlas.charts.chartOfTriangle[t] = chart;
    atlas.charts.charts[static_cast<std::size_t>(chart)].triangles.push_back(t);
  }
  // Each chart in texels of its page, relative to the texel its lowest corner lies in.
  for (Chart& chart : atlas.charts.charts) {
    const int page = atlas.uvs.trianglePage[chart.triangles.front()];
    const PageSize& size = atlas.pages[static_cast<std::size_t>(page)];
    const glm::vec2 scale(static_cast<float>(size.width), static_cast<float>(size.height));
    glm::vec2 low(std::numeric_limits<float>::max());
    for (std::uint32_t t : chart.triangles)
      for (int k = 0; k < 3; ++k) low = glm::min(low, atlas.uvs.cornerUVs[3 * t + k] * scale);
    const glm::ivec2 offset(static_cast<int>(std::floor(low.x)),
                            static_cast<int>(std::floor(low.y)));
    for (std::uint32_t t : chart.triangles)
      for (int k = 0; k < 3; ++k)
        chart.uvs.push_back(atlas.uvs.cornerUVs[3 * t + k] * scale - glm::vec2(offset));
    atlas.placements.push_back(ChartPlacement{page, offset, false});
  }
}

}  // namespace

Atlas atlasFromLightmapUVs(const Scene& scene, float texelsPerUnit, const PackOptions& options,
                           AtlasStats* stats) {
  const std::string& file = scene.sourcePath;
  if (scene.texcoords1.empty())
    throw Error(fmt::format(
        "{}: atlasFromLightmapUVs needs light-map UVs (TEXCOORD_1) on every primitive", file));
  if (!(texelsPerUnit > 0))
    throw OptionsError(
        "UnwrapOptions::texelsPerUnit",
        fmt::format("UnwrapOptions::texelsPerUnit {} is not positive", texelsPerUnit));
  const std::size_t triangleCount = scene.triangles.size();
  Atlas atlas;
  atlas.charts.mode = UnwrapMode::Charts;
  atlas.charts.texelsPerUnit = texelsPerUnit;
  atlas.uvs.cornerUVs.resize(3 * triangleCount);
  atlas.uvs.trianglePage.assign(triangleCount, 0);

  pagesFromUVs(scene, texelsPerUnit, options, atlas);
  chartsFromUVs(scene, atlas);
  // The file's own UVs may break what a packed atlas never does; say so (the bake goes on: they
  // are the user's to fix).
  const AtlasStats measured = measureAtlas(scene, atlas, options.padding);
  if (measured.overlappingTexels > 0 || measured.paddingViolations > 0)
    atlas.warnings.push_back(fmt::format(
        "TEXCOORD_1 has {} texels covered by more than one chart and {} padding violations: "
        "light will bleed between them",
        measured.overlappingTexels, measured.paddingViolations));
  if (stats) *stats = measured;
  return atlas;
}

}  // namespace lightbake

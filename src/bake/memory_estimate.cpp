// The bake's memory, estimated before it is allocated (bake.h, memory.h).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include <lightbake/bake.h>
#include <lightbake/memory.h>

#include "bake/memory_estimate.h"
#include "core/math.h"
#include "core/memory_budget.h"

namespace lightbake {

namespace {

// Measured on the Cornell box example (docs/ALGORITHMS.md, "Memory budgets"): the process's peak
// over the page texels and sample points of bakes of 10^6 to 1.7 x 10^7 page texels (smaller
// bakes are dominated by the process's base, about 15 MB).
constexpr std::uint64_t kBytesPerPageTexel = 80;
constexpr std::uint64_t kBytesPerPageTexelAo = 8;
// Directional light maps (BakeOptions::directional): r per texel, its filter's two copies, the
// moments' sums (two vec4 a covered texel) and the encoded EXR and PNG. bench/directional.py
// measured 12 more bytes a page texel at the peak (the Cornell box at 400 texels a metre:
// 524288 page texels, 100.7 MiB against 94.7 flat); twice that, as the arrays are not all
// alive at the peak on every scene.
constexpr std::uint64_t kBytesPerPageTexelDirectional = 24;
constexpr std::uint64_t kBytesPerSamplePoint = 100;
// Covered texels over the charts' UV area in texels: conservative rasterization takes in the
// texels that a chart's edge crosses (measured 1.00 on the Cornell box at 1024 texels a metre:
// 2034001 covered, 0.4836 x 2048^2 of UV area).
constexpr double kCoveredOverArea = 1.1;

// The fraction of what is left under the limit at which a density's bake would fit: the estimate
// grows with the square of the density.
double densityFactorThatFits(std::uint64_t estimate, std::uint64_t room) {
  return std::sqrt(static_cast<double>(room) /
                   static_cast<double>(std::max<std::uint64_t>(1, estimate)));
}

}  // namespace

std::uint64_t atlasBakeEstimate(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                                std::uint64_t& pageTexels, std::uint64_t& coveredTexels);

std::uint64_t bakeMemoryEstimate(std::uint64_t pageTexels, std::uint64_t coveredTexels,
                                 const BakeOptions& options) {
  const std::uint64_t perPageTexel = kBytesPerPageTexel +
                                     (options.aoDistance > 0 ? kBytesPerPageTexelAo : 0) +
                                     (options.directional ? kBytesPerPageTexelDirectional : 0);
  const auto subSamples = static_cast<std::uint64_t>(std::max(1, options.supersample));
  const std::uint64_t points = saturatingMultiply(coveredTexels, subSamples * subSamples);
  return saturatingAdd(saturatingMultiply(pageTexels, perPageTexel),
                       saturatingMultiply(points, kBytesPerSamplePoint));
}

// A density below `from` at which unwrap and pack were run and the bake's estimate fits in
// `room`, or 0 when none of a few tries does: as for the pages (pack.h), every try is a real
// unwrap and pack, so that a rerun at the density named fits.
float bakeDensityThatFits(const Scene& scene, UnwrapOptions unwrapOptions,
                          const PackOptions& packOptions, const BakeOptions& options, double from,
                          std::uint64_t room) {
  constexpr int kTries = 8;
  constexpr double kStep = 0.85;
  double density = roundDown3(from);
  for (int attempt = 0; attempt < kTries && density > 0; ++attempt) {
    unwrapOptions.texelsPerUnit = static_cast<float>(density);
    std::uint64_t pageTexels = 0, coveredTexels = 0;
    try {
      const Atlas atlas = unwrapAndPack(scene, unwrapOptions, packOptions);
      const std::uint64_t estimate =
          atlasBakeEstimate(scene, atlas, options, pageTexels, coveredTexels);
      if (estimate <= room) return static_cast<float>(density);
      density = roundDown3(std::min(kStep, 0.95 * densityFactorThatFits(estimate, room)) * density);
    } catch (const PagesExceededError&) {
      density = roundDown3(kStep * density);
    }
  }
  return 0.0f;
}

void checkBakeFits(const Scene& scene, const UnwrapOptions& unwrapOptions,
                   const PackOptions& packOptions, const BakeOptions& options) {
  const float texelsPerUnit = unwrapOptions.texelsPerUnit;
  const double least = chartTexelsAtLeast(scene, texelsPerUnit);
  const auto texels = static_cast<std::uint64_t>(std::min(least, 1.8e19));
  const std::uint64_t estimate = bakeMemoryEstimate(texels, texels, options);
  const std::uint64_t limit = effectiveMemoryLimit(options.memoryLimit);
  const std::uint64_t held = residentBytes();
  if (saturatingAdd(held, estimate) <= limit) return;
  const std::uint64_t room = limit > held ? limit - held : 0;
  // Pages hold about twice the charts' area, which is up to sqrt(3) times the least: start the
  // search where such an atlas would fit.
  const double from =
      texelsPerUnit * 0.9 * densityFactorThatFits(saturatingMultiply(estimate, 4), room);
  const float fits = bakeDensityThatFits(scene, unwrapOptions, packOptions, options, from, room);
  MemoryBudget budget(limit, "BakeOptions::memoryLimit");
  budget.charge(held, "");  // within the limit: checked above
  budget.charge(estimate,
                fmt::format("{}: a bake at {:g} texels per unit ({:.3g} texels at the least)",
                            scene.sourcePath, texelsPerUnit, least),
                fits > 0 ? fmt::format("; UnwrapOptions::texelsPerUnit {:.3g} fits", fits)
                         : "; lower UnwrapOptions::texelsPerUnit or BakeOptions::supersample");
}

// bakeMemoryEstimate for `atlas`, with its covered texels from its UVs' area; `pageTexels` and
// `coveredTexels` get the counts.
std::uint64_t atlasBakeEstimate(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                                std::uint64_t& pageTexels, std::uint64_t& coveredTexels) {
  pageTexels = 0;
  for (const PageSize& page : atlas.pages)
    pageTexels += static_cast<std::uint64_t>(page.width) * static_cast<std::uint64_t>(page.height);
  double covered = 0.0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const int p = atlas.uvs.trianglePage[t];
    if (scene.triangleDegenerate[t] || p < 0 || static_cast<std::size_t>(p) >= atlas.pages.size())
      continue;
    const glm::vec2 a = atlas.uvs.cornerUVs[3 * t], b = atlas.uvs.cornerUVs[3 * t + 1],
                    c = atlas.uvs.cornerUVs[3 * t + 2];
    const glm::dvec2 e1(b - a), e2(c - a);
    const PageSize& page = atlas.pages[static_cast<std::size_t>(p)];
    covered += 0.5 * std::abs(e1.x * e2.y - e1.y * e2.x) * page.width * page.height;
  }
  coveredTexels = static_cast<std::uint64_t>(
      std::min(static_cast<double>(pageTexels), kCoveredOverArea * covered));
  return bakeMemoryEstimate(pageTexels, coveredTexels, options);
}

void checkAtlasBakeFits(const Scene& scene, const Atlas& atlas, const BakeOptions& options) {
  std::uint64_t pageTexels = 0, coveredTexels = 0;
  const std::uint64_t estimate =
      atlasBakeEstimate(scene, atlas, options, pageTexels, coveredTexels);
  MemoryBudget budget(options.memoryLimit, "BakeOptions::memoryLimit");
  budget.charge(std::min(residentBytes(), budget.limit()), "");
  budget.charge(estimate,
                fmt::format("{}: baking {} pages of {} texels in all ({} covered, {} sample "
                            "points each)",
                            scene.sourcePath, atlas.pages.size(), pageTexels, coveredTexels,
                            options.supersample * options.supersample),
                "; lower UnwrapOptions::texelsPerUnit or BakeOptions::supersample");
}

}  // namespace lightbake

// The bake's memory, estimated before it is allocated (bake.h, memory.h).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include <lightbake/bake.h>
#include <lightbake/memory.h>

#include "bake/memory_estimate.h"
#include "core/memory_budget.h"

namespace lightbake {

namespace {

// Measured on the Cornell box example (bench/hostile_inputs.py's notes, docs/ALGORITHMS.md): the
// process's peak over the page texels and sample points of bakes from 2.6e5 to 1.7e7 page texels.
constexpr std::uint64_t kBytesPerPageTexel = 80;
constexpr std::uint64_t kBytesPerPageTexelAo = 8;
constexpr std::uint64_t kBytesPerSamplePoint = 100;
// Covered texels over the charts' UV area in texels: conservative rasterization takes in the
// texels that a chart's edge crosses (measured 1.00 to 1.05 on packed atlases).
constexpr double kCoveredOverArea = 1.1;

// The fraction of what is left under the limit at which a density's bake would fit: the estimate
// grows with the square of the density.
double densityFactorThatFits(std::uint64_t estimate, std::uint64_t room) {
  return std::sqrt(static_cast<double>(room) /
                   static_cast<double>(std::max<std::uint64_t>(1, estimate)));
}

double roundDown3(double value) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(value)) - 2);
  return std::floor(value / magnitude) * magnitude;
}

}  // namespace

std::uint64_t bakeMemoryEstimate(std::uint64_t pageTexels, std::uint64_t coveredTexels,
                                 const BakeOptions& options) {
  const std::uint64_t perPageTexel =
      kBytesPerPageTexel + (options.aoDistance > 0 ? kBytesPerPageTexelAo : 0);
  const auto subSamples = static_cast<std::uint64_t>(std::max(1, options.supersample));
  const std::uint64_t points = saturatingMultiply(coveredTexels, subSamples * subSamples);
  return saturatingAdd(saturatingMultiply(pageTexels, perPageTexel),
                       saturatingMultiply(points, kBytesPerSamplePoint));
}

void checkBakeFits(const Scene& scene, float texelsPerUnit, const BakeOptions& options) {
  const double least = chartTexelsAtLeast(scene, texelsPerUnit);
  const auto texels = static_cast<std::uint64_t>(std::min(least, 1.8e19));
  const std::uint64_t estimate = bakeMemoryEstimate(texels, texels, options);
  const std::uint64_t limit = effectiveMemoryLimit(options.memoryLimit);
  const std::uint64_t held = residentBytes();
  if (saturatingAdd(held, estimate) <= limit) return;
  const std::uint64_t room = limit > held ? limit - held : 0;
  const double fits = roundDown3(texelsPerUnit * 0.9 * densityFactorThatFits(estimate, room));
  MemoryBudget budget(limit, "BakeOptions::memoryLimit");
  budget.charge(held, "");  // within the limit: checked above
  budget.charge(estimate,
                fmt::format("{}: a bake at {:g} texels per unit ({:.3g} texels at the least)",
                            scene.sourcePath, texelsPerUnit, least),
                fits > 0 ? fmt::format("; UnwrapOptions::texelsPerUnit {:.3g} would fit", fits)
                         : std::string());
}

void checkAtlasBakeFits(const Scene& scene, const Atlas& atlas, const BakeOptions& options) {
  std::uint64_t pageTexels = 0;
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
  const auto coveredTexels = static_cast<std::uint64_t>(
      std::min(static_cast<double>(pageTexels), kCoveredOverArea * covered));
  MemoryBudget budget(options.memoryLimit, "BakeOptions::memoryLimit");
  budget.charge(std::min(residentBytes(), budget.limit()), "");
  budget.charge(bakeMemoryEstimate(pageTexels, coveredTexels, options),
                fmt::format("{}: baking {} pages of {} texels in all ({} covered, {} sample "
                            "points each)",
                            scene.sourcePath, atlas.pages.size(), pageTexels, coveredTexels,
                            options.supersample * options.supersample),
                "; lower UnwrapOptions::texelsPerUnit or BakeOptions::supersample");
}

}  // namespace lightbake

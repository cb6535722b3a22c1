// The fallback for a density that needs too many pages, in one loop: guess a density from the
// charts' area, then unwrap and pack at it, lowering it while they do not fit. Each try is a real
// unwrap and pack, as a rerun at the density named would be: unwrapping at a lower density does
// not give the same charts scaled (charts split and merge differently, each keeps at least a
// texel and its padding), so no shortcut through scaled charts can promise that a rerun fits.
#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include <lightbake/error.h>
#include <lightbake/pack.h>

#include "core/math.h"
#include "pack/pack_internal.h"

namespace lightbake {

namespace {

// The first guess fills this fraction of the pages' texels with chart area: charts grow by their
// padding and leave gaps between them, and half is about what packings of many charts reach.
constexpr double kGuessFill = 0.5;
// The first guess is at most this fraction of the density that failed, so that a near miss
// still tries a lower one.
constexpr double kGuessAtMost = 0.95;
// A try that fails lowers the density at least this much (or more where the area of its charts
// says so)...
constexpr double kStep = 0.9;
// ...and after this many tries (0.9^12: down to about a quarter) the fallback gives up, naming
// no density rather than spending more unwraps.
constexpr int kMaxTries = 12;

// The chart area of `charts`, in texels (their UVs' area: texels at the density they have).
double chartTexels(const Charts& charts) {
  double cells = 0.0;
  for (const Chart& c : charts.charts)
    for (std::size_t i = 0; i < c.triangles.size(); ++i) {
      const glm::vec2 a = c.uvs[3 * i + 1] - c.uvs[3 * i], b = c.uvs[3 * i + 2] - c.uvs[3 * i];
      cells += 0.5 * std::abs(a.x * b.y - a.y * b.x);
    }
  return cells;
}

// Where to look for a density at which `charts` fit: their area scales with the square of the
// density, so the density at which they would fill kGuessFill of the pages (at most kGuessAtMost
// of theirs), rounded down to three significant digits.
double densityGuess(const Charts& charts, const PackOptions& options) {
  const double pageSize = pageSide(options);
  const double factor =
      std::min(kGuessAtMost, std::sqrt(kGuessFill * options.maxPages * pageSize * pageSize /
                                       std::max(1.0, chartTexels(charts))));
  return roundDown3(charts.texelsPerUnit * factor);
}

}  // namespace

Atlas pack(const Scene& scene, Charts charts, const PackOptions& options) {
  const double guess = densityGuess(charts, options);
  try {
    return packing::packCharts(scene, std::move(charts), options);
  } catch (const packing::PagesExceeded& e) {
    const std::string problem = fmt::format("{}: {}", scene.sourcePath, e.message);
    throw PagesExceededError(
        problem + "; lower UnwrapOptions::texelsPerUnit or raise PackOptions::maxPages", problem,
        static_cast<float>(guess));
  }
}

float densityThatFits(const Scene& scene, UnwrapOptions unwrapOptions, const PackOptions& options,
                      float from) {
  double density = roundDown3(from);
  for (int attempt = 0; attempt < kMaxTries && density > 0; ++attempt) {
    unwrapOptions.texelsPerUnit = static_cast<float>(density);
    try {
      pack(scene, unwrap(scene, unwrapOptions), options);
      return static_cast<float>(density);
    } catch (const PagesExceededError& e) {
      const double lower = roundDown3(kStep * density);
      density = e.texelsPerUnit > 0 ? std::min(lower, roundDown3(e.texelsPerUnit)) : lower;
    }
  }
  return 0.0f;
}

double chartTexelsAtLeast(const Scene& scene, float texelsPerUnit) {
  // A planar projection keeps at least 1/sqrt(3) of a triangle's area (its normal's largest
  // component); LSCM charts are scaled to their surface's area.
  constexpr double kLeastProjectedArea = 0.57735026918962576;
  double texels = 0.0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t] || !scene.instances[scene.triangleInstance[t]].receiveLightmap)
      continue;
    const glm::uvec3 v = scene.triangles[t];
    const glm::dvec3 a(scene.positions[v.x]), b(scene.positions[v.y]), c(scene.positions[v.z]);
    const double density =
        static_cast<double>(texelsPerUnit) * scene.instances[scene.triangleInstance[t]].texelScale;
    texels += 0.5 * glm::length(glm::cross(b - a, c - a)) * density * density;
  }
  return texels * kLeastProjectedArea;
}

float defaultTexelsPerUnit(const Scene& scene, const PackOptions& pack) {
  double area = 0.0;  // square metres, times texelScale^2
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const PrimitiveInstance& inst = scene.instances[scene.triangleInstance[t]];
    if (scene.triangleDegenerate[t] || !inst.receiveLightmap) continue;
    const glm::uvec3 v = scene.triangles[t];
    const glm::dvec3 a(scene.positions[v.x]), b(scene.positions[v.y]), c(scene.positions[v.z]);
    const double scale = inst.texelScale;
    area += 0.5 * glm::length(glm::cross(b - a, c - a)) * scale * scale;
  }
  if (!(area > 0.0) || !std::isfinite(area)) return kDefaultTexelsPerUnit;
  // A quarter of the pages' texels leaves room for padding, gaps and splits.
  const double side = pageSide(pack);
  const double pagesHold = static_cast<double>(std::max(pack.maxPages, 1)) * side * side;
  const double least = std::sqrt(std::min(kDefaultLeastTexels, 0.25 * pagesHold) / area);
  return static_cast<float>(std::max<double>(kDefaultTexelsPerUnit, least));
}

namespace {

// Refuses, before unwrapping, a density whose charts could not fit on the pages even packed
// without a gap: their area alone is more than every page holds. At such a density (10^6 texels
// a metre on a level) unwrap and pack would split charts into millions of pieces first.
void checkChartsCanFit(const Scene& scene, const UnwrapOptions& unwrapOptions,
                       const PackOptions& packOptions) {
  const double least = chartTexelsAtLeast(scene, unwrapOptions.texelsPerUnit);
  const double side = pageSide(packOptions);
  const double capacity = static_cast<double>(packOptions.maxPages) * side * side;
  if (least <= capacity) return;
  const std::string problem = fmt::format(
      "{}: at {:g} texels per unit the charts cover at least {:.3g} texels, more than {} pages "
      "of {}x{} hold",
      scene.sourcePath, unwrapOptions.texelsPerUnit, least, packOptions.maxPages, side, side);
  // Where the search for a density that fits starts: the charts' least area filling half the
  // pages.
  const double guess =
      roundDown3(unwrapOptions.texelsPerUnit * std::sqrt(kGuessFill * capacity / least));
  throw PagesExceededError(problem, problem, static_cast<float>(guess));
}

// Throws `e` again with a density at which unwrap and pack were run and fit.
[[noreturn]] void refuseWithDensityThatFits(const Scene& scene, const UnwrapOptions& unwrapOptions,
                                            const PackOptions& packOptions,
                                            const PagesExceededError& e) {
  const float fits = e.texelsPerUnit > 0
                         ? densityThatFits(scene, unwrapOptions, packOptions, e.texelsPerUnit)
                         : 0.0f;
  const std::string advice =
      fits > 0 ? fmt::format(
                     "; UnwrapOptions::texelsPerUnit {:.3g} fits (or raise "
                     "PackOptions::maxPages)",
                     fits)
               : "; lower UnwrapOptions::texelsPerUnit or raise PackOptions::maxPages";
  throw PagesExceededError(e.problem + advice, e.problem, fits);
}

}  // namespace

Atlas unwrapAndPack(const Scene& scene, const UnwrapOptions& unwrapOptions,
                    const PackOptions& packOptions, UnwrapAndPackSeconds* seconds) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  // Options that pack refuses are refused by pack, after unwrap, as ever.
  bool packOptionsValid = true;
  try {
    checkPackOptions(packOptions);
  } catch (const OptionsError&) {
    packOptionsValid = false;
  }
  try {
    if (packOptionsValid && unwrapOptions.texelsPerUnit > 0)
      checkChartsCanFit(scene, unwrapOptions, packOptions);
  } catch (const PagesExceededError& e) {
    refuseWithDensityThatFits(scene, unwrapOptions, packOptions, e);
  }
  Charts charts;
  try {
    charts = unwrap(scene, unwrapOptions);
    if (seconds) seconds->unwrap = std::chrono::duration<double>(Clock::now() - start).count();
  } catch (const OptionsError& e) {  // unwrap knows the scene, not its file
    throw OptionsError(e.option, fmt::format("{}: {}", scene.sourcePath, e.what()));
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", scene.sourcePath, e.what()));
  }
  const Clock::time_point packStart = Clock::now();
  try {
    Atlas atlas = pack(scene, std::move(charts), packOptions);
    if (seconds) seconds->pack = std::chrono::duration<double>(Clock::now() - packStart).count();
    return atlas;
  } catch (const PagesExceededError& e) {
    refuseWithDensityThatFits(scene, unwrapOptions, packOptions, e);
  }
}

}  // namespace lightbake

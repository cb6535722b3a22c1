// The bake's driver: texel samples and the ray-tracing scene, then every covered texel's exact
// part and ambient occlusion once, then its sampled part in passes of path batches, in parallel
// chunks of texels, and the pages assembled. The physics is in integrator.cpp.
#include <lightbake/bake.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <lightbake/error.h>

#include "bake/bake_bench.h"
#include "bake/bake_run.h"
#include "bake/integrator.h"
#include "bake/memory_estimate.h"
#include "bake/path_batch.h"
#include "bake/sides.h"
#include "bake/surface.h"
#include "bake/texel_links.h"
#include "bake/unocclude.h"
#include "core/check.h"
#include "core/huge_pages.h"
#include "core/math.h"
#include "trace/ray_tracer.h"

namespace lightbake {

namespace {

// BakeOptions::supersample's range: up to 16 x 16 sub-samples per texel.
constexpr int kMaxSupersample = 16;

// Texels per parallel chunk: enough to amortize a chunk's set-up (its thread's batch, float
// mode, ray counters), few enough that the chunks balance over the threads.
constexpr std::size_t kTexelsPerChunk = 256;

// Without BakeOptions::samplesPerPass, the samples are taken in about this many passes.
constexpr int kDefaultPasses = 8;

// Paths per batch: enough independent paths to overlap, few enough that a batch's state stays
// in the core's caches.
constexpr std::size_t kBatchPaths = 1024;

// With unbounded bounces, paths averaging this many closest-hit rays or more (twice what
// --bounces 3 costs at most, 4) are worth a warning: the bake costs that much more than a
// capped one.
constexpr double kLongPathRays = 8.0;
// Surfaces whose albedo's largest component is this or more keep nearly every path that reaches
// them (roulette's survival is the albedo): what makes paths long.
constexpr float kWhiteAlbedo = 0.95f;

// Why a bake's paths ran long, when they did with unbounded bounces: the share of the scene's
// surface area whose material is (nearly) white, glTF's default being white. Textured materials
// count by their factor alone (an upper bound of their albedo).
std::string longPathWarning(const Scene& scene, const BakeOptions& options, double raysPerPath) {
  double area = 0.0, white = 0.0;
  bool defaultMaterial = false;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const glm::uvec3 v = scene.triangles[t];
    const double a = 0.5 * glm::length(glm::cross(scene.positions[v.y] - scene.positions[v.x],
                                                  scene.positions[v.z] - scene.positions[v.x]));
    const Material& m = scene.materials[scene.triangleMaterial[t]];
    area += a;
    if (std::max({m.baseColorFactor.r, m.baseColorFactor.g, m.baseColorFactor.b}) >= kWhiteAlbedo) {
      white += a;
      defaultMaterial = defaultMaterial || m.sourceMaterial < 0;
    }
  }
  return fmt::format(
      "paths averaged {:.1f} rays, light bouncing until Russian roulette ended it (the default, "
      "{} bounces at most), where 3 bounces take 4 rays at most: {:.0f}% of the surface "
      "area has albedo {} or more{}, so light bounces many times before it ends and the "
      "converged light costs that many rays. Give the surfaces their real albedo, or cap the "
      "bounces with BakeOptions::bounces N (exactly N bounces: cheaper, darker)",
      raysPerPath, bounceCap(options), area > 0 ? 100.0 * white / area : 0.0, kWhiteAlbedo,
      defaultMaterial ? " (triangles with no material: glTF's default is white, albedo 1)" : "");
}

void checkOptions(const BakeOptions& options) {
  if (options.samples < 1)
    throw OptionsError(
        "BakeOptions::samples",
        fmt::format("BakeOptions::samples is {}; it must be at least 1", options.samples));
  if (options.bounces < 0 && options.bounces != kUnboundedBounces)
    throw OptionsError("BakeOptions::bounces",
                       fmt::format("BakeOptions::bounces is {}; it must be at least 0, or {} "
                                   "(kUnboundedBounces: until Russian roulette ends the path)",
                                   options.bounces, kUnboundedBounces));
  if (options.supersample < 1 || options.supersample > kMaxSupersample)
    throw OptionsError("BakeOptions::supersample",
                       fmt::format("BakeOptions::supersample is {}; it must be from 1 to {}",
                                   options.supersample, kMaxSupersample));
  // A non-finite size or distance makes rays with infinite or NaN coordinates, which Embree
  // asserts against (or silently misses with) deep in the trace.
  auto finite = [](const char* field, double value) {
    if (!std::isfinite(value))
      throw OptionsError(fmt::format("BakeOptions::{}", field),
                         fmt::format("BakeOptions::{} is {}; it must be finite", field, value));
  };
  finite("aoDistance", options.aoDistance);
  finite("lightRadiusOverride", options.lightRadiusOverride);
  finite("sunAngleOverrideDegrees", options.sunAngleOverrideDegrees);
  finite("timeBudgetSeconds", options.timeBudgetSeconds);
  finite("skyMapScale", options.skyMapScale);
  for (int c = 0; c < 3; ++c) finite("skyRadiance", options.skyRadiance[c]);
  if (!(options.aoDistance >= 0))
    throw OptionsError("BakeOptions::aoDistance",
                       "BakeOptions::aoDistance must be 0 (off) or positive");
  if (options.timeBudgetSeconds < 0)
    throw OptionsError("BakeOptions::timeBudgetSeconds",
                       "BakeOptions::timeBudgetSeconds must be 0 (none) or positive");
  if (!(options.skyRadiance.x >= 0 && options.skyRadiance.y >= 0 && options.skyRadiance.z >= 0))
    throw OptionsError("BakeOptions::skyRadiance", "BakeOptions::skyRadiance must not be negative");
}

// A covered texel, with a texel ID unique over all pages (what its random streams hang on).
struct Texel {
  std::uint32_t page, index;
  std::uint64_t id;
};

// Where the integrator takes a texel's light: its sub-samples when supersampled, else its
// centre.
class TexelPoints {
 public:
  TexelPoints(const std::vector<TexelSamples>& samples, const RayTracer& tracer, int perTexel)
      : samples_(samples), tracer_(tracer), perTexel_(perTexel) {
    for (const TexelSamples& s : samples)
      LB_CHECK(s.subTriangle.empty() ||
               s.subTriangle.size() == s.triangle.size() * static_cast<std::size_t>(perTexel))
          << "a page's sub-samples are not " << perTexel << " per texel";
  }

  int perTexel() const { return perTexel_; }

  // Point k of texel t (k < perTexel()).
  void pointOf(const Texel& t, int k, SurfacePoint& point) const {
    const TexelSamples& s = samples_[t.page];
    const std::size_t j = static_cast<std::size_t>(t.index) * perTexel_ + k;
    // Every sub-sample of a covered texel has a triangle (the centre's own touches the texel);
    // the centre stands in should one not.
    if (s.subTriangle.empty() || s.subTriangle[j] < 0)
      setSurfacePoint(point, tracer_, s.position[t.index], s.normal[t.index],
                      s.geometricNormal[t.index], static_cast<std::uint32_t>(s.triangle[t.index]));
    else
      setSurfacePoint(point, tracer_, s.subPosition[j], s.subNormal[j], s.subGeometricNormal[j],
                      static_cast<std::uint32_t>(s.subTriangle[j]));
  }

  void pointsOf(const Texel& t, std::vector<SurfacePoint>& points) const {
    points.resize(static_cast<std::size_t>(perTexel_));
    for (int k = 0; k < perTexel_; ++k) pointOf(t, k, points[static_cast<std::size_t>(k)]);
  }

 private:
  const std::vector<TexelSamples>& samples_;
  const RayTracer& tracer_;
  int perTexel_;
};

// The covered texels of every page, page by page in row order, each with its texel ID.
std::vector<Texel> coveredTexels(const std::vector<TexelSamples>& samples) {
  std::vector<Texel> texels;
  std::size_t coveredCount = 0;
  for (const TexelSamples& s : samples)
    for (std::int32_t t : s.triangle) coveredCount += t >= 0 ? 1 : 0;
  texels.reserve(coveredCount);
  adviseHugePages(texels.data(), coveredCount * sizeof(Texel));
  std::uint64_t firstId = 0;
  for (std::uint32_t p = 0; p < samples.size(); ++p) {
    const TexelSamples& s = samples[p];
    for (std::uint32_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0) texels.push_back({p, i, firstId + i});
    firstId += s.triangle.size();
  }
  return texels;
}

// The result's pages, one per page of samples: zero, covered where a triangle touches, with
// their texel links (moved from `links`) and, when `ambientOcclusion`, open.
void preparePages(const std::vector<TexelSamples>& samples,
                  std::vector<std::vector<std::uint8_t>>& links, bool ambientOcclusion,
                  bool directional, bool shadowMask, std::vector<LightmapPage>& pages) {
  LB_CHECK(links.size() == samples.size()) << "texel links for another set of pages";
  for (std::uint32_t p = 0; p < samples.size(); ++p) {
    const TexelSamples& s = samples[p];
    LightmapPage page;
    page.width = s.width;
    page.height = s.height;
    const std::size_t size = s.triangle.size();
    assignLarge(page.irradianceOverPi, size, glm::vec3(0.0f));
    assignLarge(page.covered, size, std::uint8_t(0));
    assignLarge(page.sampledOverPi, size, glm::vec3(0.0f));
    assignLarge(page.backfaceFraction, size, 0.0f);
    page.links = std::move(links[p]);
    if (ambientOcclusion) assignLarge(page.ambientOcclusion, size, 1.0f);
    if (directional) assignLarge(page.directional, size, glm::vec3(0.0f));
    if (shadowMask) assignLarge(page.shadowMask, size, glm::vec4(1.0f));
    for (std::uint32_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0) page.covered[i] = 1;
    pages.push_back(std::move(page));
  }
}

// Rays traced, added up by the chunks that trace them: the exact part's and ambient occlusion's
// shadow rays, the paths' shadow rays, the paths' closest-hit rays.
struct RayCounts {
  std::atomic<std::uint64_t> exact{0}, shadow{0}, path{0};
};

// What the integration keeps per texel (texel k of the run's list) and how far it is.
struct TexelState {
  std::vector<glm::vec3> exact;  // lights without a size; empty when there are none
  std::vector<float> ao;         // ambient occlusion; empty unless BakeOptions::aoDistance
  std::vector<PathSums> sums;    // the sampled part's
  // Directional light maps: the luminance moments (M0, M1) of the exact and the sampled part;
  // empty otherwise.
  std::vector<glm::vec4> exactMoments, sampledMoments;
  std::vector<glm::vec4> mask;  // LightmapPage::shadowMask; empty without a channel
  int done = 0;                 // samples per texel in `sums`
  RayCounts rays;
};

// The exact part of every texel (lights without a size) into state.exact (when not empty), and
// its ambient occlusion into state.ao (when not empty). Texels in parallel chunks; each texel's
// value depends on its own random streams alone, so any split gives the same bytes.
void integrateExactPart(const Integrator& integrator, const std::vector<Texel>& texels,
                        const TexelPoints& points, TexelState& state) {
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, texels.size(), kTexelsPerChunk),
      [&](const tbb::blocked_range<std::size_t>& range) {
        const TracingFloatMode floatMode;
        std::uint64_t shadow = 0;
        std::vector<SurfacePoint> texelPoints;
        thread_local std::vector<ShadowQuery> queries;  // reused by the thread's texels
        for (std::size_t k = range.begin(); k != range.end(); ++k) {
          const Texel& t = texels[k];
          points.pointsOf(t, texelPoints);
          const int count = static_cast<int>(texelPoints.size());
          if (!state.exact.empty())
            state.exact[k] =
                integrator.exact(texelPoints.data(), count, queries, shadow,
                                 state.exactMoments.empty() ? nullptr : &state.exactMoments[k]);
          if (!state.ao.empty())
            state.ao[k] = integrator.ambientOcclusion(texelPoints.data(), count, t.id, shadow);
          if (!state.mask.empty())
            state.mask[k] = integrator.shadowMask(texelPoints.data(), count, t.id, queries, shadow);
        }
        state.rays.exact += shadow;
      });
}

// One pass: samples [first, last) of every texel, their path sums added to `sums` in sample
// order. A chunk's texels go in batches of about kBatchPaths paths.
void integratePass(const Integrator& integrator, const std::vector<Texel>& texels,
                   const TexelPoints& points, int first, int last,
                   tbb::enumerable_thread_specific<PathBatch>& batches, std::vector<PathSums>& sums,
                   std::vector<glm::vec4>& moments, RayCounts& rays) {
  const auto perTexel = static_cast<std::size_t>(last - first);
  const int pointsPerTexel = points.perTexel();
  const bool directional = !moments.empty();
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, texels.size(), kTexelsPerChunk),
      [&](const tbb::blocked_range<std::size_t>& range) {
        const TracingFloatMode floatMode;
        std::uint64_t shadow = 0, path = 0;
        PathBatch& batch = batches.local();
        for (std::size_t k0 = range.begin(); k0 != range.end();) {
          // Start the paths of as many texels as fit the batch (one at least)
          batch.paths.clear();
          std::size_t k = k0;
          for (; k != range.end() && (k == k0 || batch.paths.size() + perTexel <= kBatchPaths);
               ++k) {
            const std::uint64_t seed = integrator.texelSeed(texels[k].id);
            for (int s = first; s < last; ++s)
              points.pointOf(texels[k], s % pointsPerTexel,
                             Integrator::startPath(batch, seed, s).vertex);
          }
          integrator.trace(batch, shadow, path);
          // Add each texel's paths, in sample order
          for (std::size_t j = k0; j != k; ++j)
            for (std::size_t s = 0; s < perTexel; ++s) {
              const PathState& path = batch.paths[(j - k0) * perTexel + s];
              const PathSums& from = path.sums;
              PathSums& to = sums[j];
              to.direct += from.direct;
              to.indirect += from.indirect;
              to.backfaceHits += from.backfaceHits;
              to.firstRays += from.firstRays;
              if (directional) {
                // The path's indirect light came in along its first ray.
                glm::vec4& m = moments[j];
                m += path.moments;
                const float indirect = luminance(from.indirect);
                if (path.firstCosine > 1e-6f && indirect > 0.0f) {
                  const float weight = indirect / path.firstCosine;
                  m += glm::vec4(weight, weight * path.firstDirection);
                }
              }
            }
          k0 = k;
        }
        rays.shadow += shadow;
        rays.path += path;
      });
}

// The sampled part of every texel into state.sums, from state.done on, in passes until
// `samples` per texel are in or the time budget is spent (at least one pass when any samples
// are missing); `afterPass` after each. Passes end at multiples of the pass size, so a bake
// resumed from any pass takes the same passes on as one that went through.
void integrateSampledPart(const Integrator& integrator, const BakeOptions& options, int samples,
                          const std::vector<Texel>& texels, const TexelPoints& points,
                          std::chrono::steady_clock::time_point integrateStart, TexelState& state,
                          const std::function<void()>& afterPass) {
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - integrateStart).count();
  };
  // Whole rounds of sub-samples per pass, so that a bake stopped by its time budget still
  // weighs every part of each texel the same.
  const int pointsPerTexel = points.perTexel();
  const int requestedPass =
      std::max(1, options.samplesPerPass > 0 ? options.samplesPerPass
                                             : (samples + kDefaultPasses - 1) / kDefaultPasses);
  const int passSize = (requestedPass + pointsPerTexel - 1) / pointsPerTexel * pointsPerTexel;
  // A batch per thread, kept over chunks and passes: its buffers reach their size once, where
  // a batch per chunk would grow them again (allocations, copies) every chunk.
  tbb::enumerable_thread_specific<PathBatch> batches;
  while (state.done < samples) {
    const int first = state.done;
    const int last = std::min(samples, (first / passSize + 1) * passSize);
    integratePass(integrator, texels, points, first, last, batches, state.sums,
                  state.sampledMoments, state.rays);
    state.done = last;
    if (afterPass) afterPass();
    if (options.progress) options.progress(BakeProgress{state.done, samples, elapsed()});
    if (options.timeBudgetSeconds > 0 && elapsed() >= options.timeBudgetSeconds) break;
  }
}

// Each texel's E/pi (exact part + the mean of its state.done paths), its sampled part, the
// share of its first rays that saw a back face and its ambient occlusion, into its page.
void writeTexels(const std::vector<Texel>& texels, const TexelState& state,
                 std::vector<LightmapPage>& pages) {
  for (std::size_t k = 0; k < texels.size(); ++k) {
    LightmapPage& page = pages[texels[k].page];
    const PathSums& s = state.sums[k];
    if (!state.exactMoments.empty()) {  // directional: M1 / M0 of the incoming luminance
      const glm::vec4 m =
          state.exactMoments[k] + state.sampledMoments[k] / static_cast<float>(state.done);
      page.directional[texels[k].index] =
          m.x > 0.0f ? glm::vec3(m.y, m.z, m.w) / m.x : glm::vec3(0.0f);
    }
    const glm::vec3 sampled = (s.direct + s.indirect) / static_cast<float>(state.done);
    page.irradianceOverPi[texels[k].index] =
        (state.exact.empty() ? glm::vec3(0.0f) : state.exact[k]) + sampled;
    page.sampledOverPi[texels[k].index] = sampled;
    page.backfaceFraction[texels[k].index] =
        s.firstRays > 0 ? static_cast<float>(s.backfaceHits) / s.firstRays : 0.0f;
    if (!state.ao.empty()) page.ambientOcclusion[texels[k].index] = state.ao[k];
    if (!state.mask.empty()) page.shadowMask[texels[k].index] = state.mask[k];
  }
}

// Texel samples for the bake: rasterized, each double-sided chart turned to the side it is
// baked for, moved out of geometry; with the chart counts in result.stats.
void prepareSamples(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                    const RayTracer& tracer, BakeResult& result) {
  result.samples = rasterizeTexels(scene, atlas, options.supersample);
  result.chartFromBack =
      chooseBackCharts(scene, atlas, tracer, result.samples, options.doubleSided);
  turnToBack(atlas, result.chartFromBack, result.samples);
  for (std::size_t c = 0; c < atlas.charts.charts.size(); ++c) {
    const Chart& chart = atlas.charts.charts[c];
    if (!chart.triangles.empty() &&
        scene.materials[scene.triangleMaterial[chart.triangles[0]]].doubleSided)
      ++result.stats.doubleSidedCharts;
    result.stats.backCharts += result.chartFromBack[c];
    if (scene.instances[chart.instance].backOf >= 0) ++result.stats.backSideCharts;
  }
  if (options.unocclude)
    result.stats.unoccludedTexels = unoccludeTexels(scene, atlas, tracer, result.samples);
}

// The farm's view of a run's texels: which shard bakes each tile, this shard's tiles.
struct ShardPlan {
  std::vector<std::vector<std::int32_t>> owners;  // shardOfTiles
  ShardTiles tiles;                               // of run.shard
};

ShardPlan planShards(const std::vector<TexelSamples>& samples, const Shard& shard) {
  ShardPlan plan;
  plan.owners = shardOfTiles(samples, shard.count);
  for (std::uint32_t p = 0; p < plan.owners.size(); ++p)
    for (std::uint32_t t = 0; t < plan.owners[p].size(); ++t)
      if (plan.owners[p][t] == shard.index) {
        plan.tiles.pages.push_back(p);
        plan.tiles.tiles.push_back(t);
      }
  return plan;
}

std::int32_t ownerOf(const ShardPlan& plan, const std::vector<TexelSamples>& samples,
                     const Texel& t) {
  return plan.owners[t.page][tileOfTexel(t.index, samples[t.page].width)];
}

// The columns that sums files of this bake carry: exact part and ambient occlusion when made.
void checkColumns(const BakeSums& sums, bool exact, bool ao) {
  if (exact != !sums.exact.empty() || ao != !sums.ambientOcclusion.empty())
    throw Error(
        fmt::format("{}: its columns do not fit this bake (exact part {}, ambient "
                    "occlusion {}; the bake has {} and {})",
                    sums.source, sums.exact.empty() ? "absent" : "present",
                    sums.ambientOcclusion.empty() ? "absent" : "present", exact ? "one" : "none",
                    ao ? "one" : "none"));
}

// Texel j of `from` as texel k of `state`.
void copyTexel(const BakeSums& from, std::size_t j, TexelState& state, std::size_t k) {
  if (!state.exact.empty()) state.exact[k] = from.exact[j];
  if (!state.ao.empty()) state.ao[k] = from.ambientOcclusion[j];
  PathSums& s = state.sums[k];
  s.direct = from.direct[j];
  s.indirect = from.indirect[j];
  s.backfaceHits = from.backfaceHits[j];
  s.firstRays = from.firstRays[j];
}

// The sums a run goes on from: this shard's checkpoint (its tiles those of the plan).
void resumeFrom(const BakeSums& from, const ShardPlan& plan, const std::vector<Texel>& texels,
                TexelState& state) {
  if (from.tilePages != plan.tiles.pages || from.tiles != plan.tiles.tiles ||
      from.texels() != texels.size())
    throw Error(
        fmt::format("{}: its tiles are not those of shard {} of {} of this atlas ({} "
                    "texels, this shard has {})",
                    from.source, from.shard.index, from.shard.count, from.texels(), texels.size()));
  checkColumns(from, !state.exact.empty(), !state.ao.empty());
  for (std::size_t k = 0; k < texels.size(); ++k) copyTexel(from, k, state, k);
  state.done = from.samplesDone;
  state.rays.exact = from.exactShadowRays;
  state.rays.shadow = from.pathShadowRays;
  state.rays.path = from.pathRays;
}

// Every texel's sums from the parts of a sharded bake, each shard once (checkShardSet): each
// part's texels in order are its tiles' covered texels in the bake's order.
void takeParts(const std::vector<BakeSums>& parts, const std::vector<TexelSamples>& samples,
               const std::vector<Texel>& texels, TexelState& state) {
  const int count = parts.at(0).shard.count;
  const ShardPlan plan = planShards(samples, Shard{0, count});
  std::vector<const BakeSums*> byShard(static_cast<std::size_t>(count), nullptr);
  for (const BakeSums& p : parts) byShard.at(static_cast<std::size_t>(p.shard.index)) = &p;
  std::vector<std::size_t> next(byShard.size(), 0), expected(byShard.size(), 0);
  for (const Texel& t : texels) ++expected[static_cast<std::size_t>(ownerOf(plan, samples, t))];
  for (std::size_t i = 0; i < byShard.size(); ++i) {
    LB_CHECK(byShard[i] != nullptr) << "shard " << i << " missing: not checked by checkShardSet";
    const ShardPlan own = planShards(samples, Shard{static_cast<int>(i), count});
    const BakeSums& p = *byShard[i];
    if (p.tilePages != own.tiles.pages || p.tiles != own.tiles.tiles || p.texels() != expected[i])
      throw Error(
          fmt::format("{}: its tiles are not those of shard {} of {} of this atlas ({} "
                      "texels, the shard has {})",
                      p.source, i, count, p.texels(), expected[i]));
    checkColumns(p, !state.exact.empty(), !state.ao.empty());
  }
  for (std::size_t k = 0; k < texels.size(); ++k) {
    const auto i = static_cast<std::size_t>(ownerOf(plan, samples, texels[k]));
    copyTexel(*byShard[i], next[i]++, state, k);
  }
  state.done = parts[0].samplesDone;
  for (const BakeSums& p : parts) {
    state.rays.exact += p.exactShadowRays;
    state.rays.shadow += p.pathShadowRays;
    state.rays.path += p.pathRays;
  }
}

// The run's state as a sums file holds it.
void snapshot(const BakeRun& run, const ShardPlan& plan, const TexelState& state, int samples,
              BakeSums& out) {
  LB_CHECK(run.identity != nullptr) << "a checkpoint without the bake's identity";
  out = *run.identity;
  out.shard = run.shard;
  out.samplesDone = state.done;
  out.samplesWanted = samples;
  out.tilePages = plan.tiles.pages;
  out.tiles = plan.tiles.tiles;
  out.exact = state.exact;
  out.ambientOcclusion = state.ao;
  const std::size_t n = state.sums.size();
  out.direct.resize(n);
  out.indirect.resize(n);
  out.backfaceHits.resize(n);
  out.firstRays.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    out.direct[k] = state.sums[k].direct;
    out.indirect[k] = state.sums[k].indirect;
    out.backfaceHits[k] = state.sums[k].backfaceHits;
    out.firstRays[k] = state.sums[k].firstRays;
  }
  out.exactShadowRays = state.rays.exact.load();
  out.pathShadowRays = state.rays.shadow.load();
  out.pathRays = state.rays.path.load();
}

// The figures of a finished bake: samples, bounces, rays, and the long-path warning.
void finishStats(const Scene& scene, const BakeOptions& options, const TexelState& state,
                 std::size_t texels, BakeResult& result) {
  result.stats.samples = state.done;
  result.stats.supersample = options.supersample;
  result.stats.bounces = options.bounces;
  result.stats.bounceCap = bounceCap(options);
  const double paths = static_cast<double>(texels) * state.done;
  const double raysPerPath = paths > 0 ? state.rays.path.load() / paths : 0.0;
  if (options.bounces == kUnboundedBounces && raysPerPath >= kLongPathRays)
    result.warnings.push_back(longPathWarning(scene, options, raysPerPath));
  result.stats.shadowRays = state.rays.exact.load() + state.rays.shadow.load();
  result.stats.pathRays = state.rays.path.load();
}

// The texels' light: from the parts (a merge), or integrated, going on from run.resume.
void integrateTexels(const Integrator& integrator, const BakeOptions& options, int samples,
                     const BakeRun& run, const ShardPlan& plan, const BakeResult& result,
                     const std::vector<Texel>& texels, const TexelPoints& points,
                     TexelState& state) {
  if (run.parts) {
    takeParts(*run.parts, result.samples, texels, state);
    return;
  }
  const auto integrateStart = std::chrono::steady_clock::now();
  bool exactDone = false;
  if (run.resume) {
    resumeFrom(*run.resume, plan, texels, state);
    // Ambient occlusion casts as many rays as the bake takes samples: made again when that
    // changed (and with it the exact part, whose rays are counted together).
    exactDone = run.resume->samplesWanted == samples || state.ao.empty();
    if (!exactDone) state.rays.exact = 0;
  }
  if (!exactDone && (!state.exact.empty() || !state.ao.empty() || !state.mask.empty()))
    integrateExactPart(integrator, texels, points, state);
  std::function<void()> afterPass;
  BakeSums sums;  // kept over the passes: its columns are allocated (and paged in) once
  if (run.checkpoint && *run.checkpoint)
    afterPass = [&] {
      snapshot(run, plan, state, samples, sums);
      (*run.checkpoint)(sums);
    };
  integrateSampledPart(integrator, options, samples, texels, points, integrateStart, state,
                       afterPass);
}

}  // namespace

void checkBakeOptions(const BakeOptions& options) {
  checkOptions(options);
}

int bounceCap(const BakeOptions& options) {
  return options.bounces == kUnboundedBounces ? kBounceCap : options.bounces;
}

int samplesPerTexel(const BakeOptions& options) {
  const int subSamples = options.supersample * options.supersample;
  return subSamples > 0 ? (options.samples + subSamples - 1) / subSamples * subSamples
                        : options.samples;
}

BakeResult bake(const Scene& scene, const Atlas& atlas, const BakeOptions& options) {
  return bakeRecordingRays(scene, atlas, options, nullptr);
}

BakeResult bakeRecordingRays(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                             std::vector<RecordedRay>* rays) {
  return runBake(scene, atlas, options, BakeRun{}, rays);
}

BakeResult runBake(const Scene& scene, const Atlas& atlas, const BakeOptions& options,
                   const BakeRun& run, std::vector<RecordedRay>* rays) {
  checkOptions(options);
  // The sums files (farm.h) hold no directional moments yet.
  if (options.directional &&
      (run.identity || run.resume || run.parts || run.sums || (run.checkpoint && *run.checkpoint)))
    throw OptionsError("BakeOptions::directional",
                       "directional light maps cannot be baked in shards or from checkpoints "
                       "yet: bake them in one run");
  if (options.shadowmask &&
      (run.identity || run.resume || run.parts || run.sums || (run.checkpoint && *run.checkpoint)))
    throw OptionsError("BakeOptions::shadowmask",
                       "shadow masks cannot be baked in shards or from checkpoints yet: bake "
                       "them in one run");
  LB_CHECK(scene.triangleMaterial.size() == scene.triangles.size() &&
           scene.triangleDegenerate.size() == scene.triangles.size())
      << "the scene's per-triangle arrays differ in size";
  LB_CHECK(atlas.uvs.cornerUVs.size() == 3 * scene.triangles.size())
      << "the atlas has light-map UVs for " << atlas.uvs.cornerUVs.size() / 3
      << " triangles, the scene " << scene.triangles.size() << ": it is not this scene's atlas";
  const int samples = samplesPerTexel(options);
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<tbb::global_control> threadLimit;
  if (options.threads > 0)
    threadLimit = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(options.threads));

  checkAtlasBakeFits(scene, atlas, options);
  // Texel samples, moved out of geometry, and (for the pages) which neighbours see each other
  BakeResult result;
  RayTracer tracer(scene, /*bake=*/true);
  prepareSamples(scene, atlas, options, tracer, result);
  const bool pages = run.sums == nullptr;  // a shard's run makes sums, not pages
  std::vector<Texel> texels = coveredTexels(result.samples);
  result.stats.texels = texels.size();
  result.shadowMaskLights = shadowMaskChannels(scene, options, &result.warnings);
  const bool shadowMask = !result.shadowMaskLights.empty();
  if (pages) {
    std::vector<std::vector<std::uint8_t>> links = linkTexels(atlas, tracer, result.samples);
    preparePages(result.samples, links, options.aoDistance > 0, options.directional, shadowMask,
                 result.pages);
  }
  // A shard's texels: those of its tiles
  ShardPlan plan;
  if (run.identity) plan = planShards(result.samples, run.shard);
  if (run.shard.count > 1)
    texels.erase(std::remove_if(texels.begin(), texels.end(),
                                [&](const Texel& t) {
                                  return ownerOf(plan, result.samples, t) != run.shard.index;
                                }),
                 texels.end());
  if (rays) tracer.startRecording();
  const Integrator integrator(scene, options, samples, tracer);
  if (result.stats.texels == 0)
    result.warnings.push_back(
        "no texel to bake: every triangle is degenerate in the light-map UVs or too small for "
        "the texel density");
  if (!integrator.hasLight())
    result.warnings.push_back(
        "nothing gives light (no lights, no emissive surfaces, no sky): the light maps are black");
  // Per texel: the exact part (lights without a size), ambient occlusion, the sampled part's sums
  TexelState state;
  if (integrator.hasExactPart()) assignLarge(state.exact, texels.size(), glm::vec3(0.0f));
  if (options.aoDistance > 0) assignLarge(state.ao, texels.size(), 1.0f);
  if (shadowMask) assignLarge(state.mask, texels.size(), glm::vec4(1.0f));
  assignLarge(state.sums, texels.size(), PathSums{});
  if (options.directional) {
    assignLarge(state.exactMoments, texels.size(), glm::vec4(0.0f));
    assignLarge(state.sampledMoments, texels.size(), glm::vec4(0.0f));
  }

  // Integrate: the exact part and ambient occlusion once, then the sampled part in passes
  // What came before sets up the integration's input and output (texel samples, the pages' and
  // texels' buffers, whose first touch of fresh memory costs page faults) but traces no ray of
  // it: integrateSeconds leaves it out.
  const auto integrateStart = std::chrono::steady_clock::now();
  const TexelPoints points(result.samples, tracer, options.supersample * options.supersample);
  integrateTexels(integrator, options, samples, run, plan, result, texels, points, state);
  if (run.sums) {
    snapshot(run, plan, state, samples, *run.sums);
  } else {
    writeTexels(texels, state, result.pages);
    markOpenTexels(scene, atlas, tracer, result.samples, result.pages);
  }
  finishStats(scene, options, state, texels.size(), result);
  if (rays) *rays = tracer.takeRecorded();
  result.stats.integrateSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - integrateStart).count();
  result.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightbake

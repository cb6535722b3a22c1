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

// The result's pages, one per page of samples: zero, covered where a triangle touches, with
// their texel links (moved from `links`) and, when `ambientOcclusion`, open. Returns the
// covered texels, page by page in row order.
std::vector<Texel> preparePages(const std::vector<TexelSamples>& samples,
                                std::vector<std::vector<std::uint8_t>>& links,
                                bool ambientOcclusion, bool directional,
                                std::vector<LightmapPage>& pages) {
  LB_CHECK(links.size() == samples.size()) << "texel links for another set of pages";
  std::vector<Texel> texels;
  std::size_t coveredCount = 0;
  for (const TexelSamples& s : samples)
    for (std::int32_t t : s.triangle) coveredCount += t >= 0 ? 1 : 0;
  texels.reserve(coveredCount);
  adviseHugePages(texels.data(), coveredCount * sizeof(Texel));
  std::uint64_t firstId = 0;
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
    for (std::uint32_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0) {
        page.covered[i] = 1;
        texels.push_back({p, i, firstId + i});
      }
    firstId += s.triangle.size();
    pages.push_back(std::move(page));
  }
  return texels;
}

// Rays traced, added up by the chunks that trace them.
struct RayCounts {
  std::atomic<std::uint64_t> shadow{0}, path{0};
};

// The exact part of every texel (lights without a size) into exactPart (when not empty), its
// moments into exactMoments (when not empty: directional light maps), and its ambient occlusion
// into its page (when options.aoDistance > 0). Texels in parallel chunks; each texel's value
// depends on its own random streams alone, so any split gives the same bytes.
void integrateExactPart(const Integrator& integrator, const BakeOptions& options,
                        const std::vector<Texel>& texels, const TexelPoints& points,
                        std::vector<glm::vec3>& exactPart, std::vector<glm::vec4>& exactMoments,
                        std::vector<LightmapPage>& pages, RayCounts& rays) {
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
          if (!exactPart.empty())
            exactPart[k] = integrator.exact(texelPoints.data(), count, queries, shadow,
                                            exactMoments.empty() ? nullptr : &exactMoments[k]);
          if (options.aoDistance > 0)
            pages[t.page].ambientOcclusion[t.index] =
                integrator.ambientOcclusion(texelPoints.data(), count, t.id, shadow);
        }
        rays.shadow += shadow;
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

// The sampled part of every texel into `sums`, in passes until `samples` per texel are in or
// the time budget is spent (always at least one pass). Returns the samples per texel taken.
int integrateSampledPart(const Integrator& integrator, const BakeOptions& options, int samples,
                         const std::vector<Texel>& texels, const TexelPoints& points,
                         std::chrono::steady_clock::time_point integrateStart,
                         std::vector<PathSums>& sums, std::vector<glm::vec4>& moments,
                         RayCounts& rays) {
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
  int done = 0;
  while (done < samples) {
    const int first = done, last = std::min(samples, done + passSize);
    integratePass(integrator, texels, points, first, last, batches, sums, moments, rays);
    done = last;
    if (options.progress) options.progress(BakeProgress{done, samples, elapsed()});
    if (options.timeBudgetSeconds > 0 && elapsed() >= options.timeBudgetSeconds) break;
  }
  return done;
}

// Each texel's E/pi (exact part + the mean of its `samples` paths), its sampled part, the
// share of its first rays that saw a back face and, for directional light maps (exactMoments
// sized), its M1 / M0, into its page.
void writeTexels(const std::vector<Texel>& texels, const std::vector<glm::vec3>& exactPart,
                 const std::vector<glm::vec4>& exactMoments, const std::vector<PathSums>& sums,
                 const std::vector<glm::vec4>& sampledMoments, int samples,
                 std::vector<LightmapPage>& pages) {
  for (std::size_t k = 0; k < texels.size(); ++k) {
    LightmapPage& page = pages[texels[k].page];
    const PathSums& s = sums[k];
    if (exactMoments.size() == texels.size()) {
      const glm::vec4 m = exactMoments[k] + sampledMoments[k] / static_cast<float>(samples);
      page.directional[texels[k].index] =
          m.x > 0.0f ? glm::vec3(m.y, m.z, m.w) / m.x : glm::vec3(0.0f);
    }
    const glm::vec3 sampled = (s.direct + s.indirect) / static_cast<float>(samples);
    page.irradianceOverPi[texels[k].index] =
        (exactPart.empty() ? glm::vec3(0.0f) : exactPart[k]) + sampled;
    page.sampledOverPi[texels[k].index] = sampled;
    page.backfaceFraction[texels[k].index] =
        s.firstRays > 0 ? static_cast<float>(s.backfaceHits) / s.firstRays : 0.0f;
  }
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
  checkOptions(options);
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
  // Texel samples, moved out of geometry, and which neighbours see each other
  BakeResult result;
  result.samples = rasterizeTexels(scene, atlas, options.supersample);
  RayTracer tracer(scene, /*bake=*/true);
  result.chartFromBack =
      chooseBackCharts(scene, atlas, tracer, result.samples, options.doubleSided);
  turnToBack(atlas, result.chartFromBack, result.samples);
  for (std::size_t c = 0; c < atlas.charts.charts.size(); ++c) {
    const Chart& chart = atlas.charts.charts[c];
    if (!chart.triangles.empty() &&
        scene.materials[scene.triangleMaterial[chart.triangles[0]]].doubleSided)
      ++result.stats.doubleSidedCharts;
    result.stats.backCharts += result.chartFromBack[c];
  }
  if (options.unocclude)
    result.stats.unoccludedTexels = unoccludeTexels(scene, atlas, tracer, result.samples);
  std::vector<std::vector<std::uint8_t>> links = linkTexels(atlas, tracer, result.samples);
  if (rays) tracer.startRecording();
  const Integrator integrator(scene, options, samples, tracer);

  // The pages and the covered texels
  const std::vector<Texel> texels = preparePages(result.samples, links, options.aoDistance > 0,
                                                 options.directional, result.pages);
  result.stats.texels = texels.size();
  if (texels.empty())
    result.warnings.push_back(
        "no texel to bake: every triangle is degenerate in the light-map UVs or too small for "
        "the texel density");
  if (!integrator.hasLight())
    result.warnings.push_back(
        "nothing gives light (no lights, no emissive surfaces, no sky): the light maps are black");
  // Per texel: the exact part (lights without a size) and the sampled part's sums.
  std::vector<glm::vec3> exactPart;
  if (integrator.hasExactPart()) assignLarge(exactPart, texels.size(), glm::vec3(0.0f));
  // Directional light maps: the exact part's moments (zero without one).
  std::vector<glm::vec4> exactMoments, sampledMoments;
  if (options.directional) {
    assignLarge(exactMoments, texels.size(), glm::vec4(0.0f));
    assignLarge(sampledMoments, texels.size(), glm::vec4(0.0f));
  }
  std::vector<PathSums> sampledSum;
  assignLarge(sampledSum, texels.size(), PathSums{});

  // Integrate: the exact part and ambient occlusion once, then the sampled part in passes
  // What came before sets up the integration's input and output (texel samples, the pages' and
  // texels' buffers, whose first touch of fresh memory costs page faults) but traces no ray of
  // it: integrateSeconds leaves it out.
  const auto integrateStart = std::chrono::steady_clock::now();
  const TexelPoints points(result.samples, tracer, options.supersample * options.supersample);
  RayCounts rayCounts;
  if (integrator.hasExactPart() || options.aoDistance > 0)
    integrateExactPart(integrator, options, texels, points, exactPart, exactMoments, result.pages,
                       rayCounts);
  const int done = integrateSampledPart(integrator, options, samples, texels, points,
                                        integrateStart, sampledSum, sampledMoments, rayCounts);
  writeTexels(texels, exactPart, exactMoments, sampledSum, sampledMoments, done, result.pages);
  markOpenTexels(scene, atlas, tracer, result.samples, result.pages);

  result.stats.samples = done;
  result.stats.supersample = options.supersample;
  result.stats.bounces = options.bounces;
  result.stats.bounceCap = bounceCap(options);
  const double paths = static_cast<double>(texels.size()) * done;
  const double raysPerPath = paths > 0 ? rayCounts.path.load() / paths : 0.0;
  if (options.bounces == kUnboundedBounces && raysPerPath >= kLongPathRays)
    result.warnings.push_back(longPathWarning(scene, options, raysPerPath));
  if (rays) *rays = tracer.takeRecorded();
  result.stats.integrateSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - integrateStart).count();
  result.stats.shadowRays = rayCounts.shadow.load();
  result.stats.pathRays = rayCounts.path.load();
  result.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightbake

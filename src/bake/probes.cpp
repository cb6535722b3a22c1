// Light probes (probes.h): placement on a grid or at the user's points, validity from back-face
// hits and the nearest surface, and L2 spherical harmonics of incoming radiance by Monte Carlo
// with the bake's integrator.
//
// This work follows:
// - Ramamoorthi and Hanrahan 2001, "An Efficient Representation for Irradiance Environment
//   Maps": the real SH basis up to L2, its constants, and the cosine lobe's convolution
//   constants (pi, 2 pi / 3, pi / 4);
// - Sloan 2008, "Stupid Spherical Harmonics (SH) Tricks": the index order k = l (l + 1) + m;
// - Unity's light probes and Godot's LightmapGI probes for the validity rule (a probe that sees
//   back faces in many directions is inside geometry).
#include <lightbake/probes.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <lightbake/error.h>

#include "bake/integrator.h"
#include "bake/path_batch.h"
#include "core/math.h"
#include "core/random.h"
#include "trace/ray_tracer.h"

namespace lightbake {

namespace {

// A probe's streams: the bake's seed and the probe's index with this mixed in, so that they are
// not those of the texel with the same index. Its direction stream is apart from its paths'.
constexpr std::uint64_t kProbeSeedSalt = 0x9B0BE5ull;
constexpr std::uint64_t kDirectionSalt = 0xD12EC7ull;
// Auto placement: the spacing grows by this factor until the grid fits maxAutoProbes.
constexpr float kAutoSpacingStep = 1.1f;
// An axis of no extent (a flat scene) counts as this share of the largest for Auto's volume.
constexpr float kFlatAxisShare = 1e-3f;
// The minimum distance's defaults: a share of the spacing, or of the bounds' diagonal.
constexpr float kMinDistancePerSpacing = 0.1f;
constexpr float kMinDistancePerDiagonal = 1e-3f;
constexpr int kMinimumSamples = 16;

glm::vec3 uniformSphereDirection(const glm::vec2& u) {
  const float z = 1.0f - 2.0f * u.x;
  const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
  const float phi = 2.0f * kPiF * u.y;
  return glm::vec3(r * std::cos(phi), r * std::sin(phi), z);
}

// Probes per axis for `spacing` over `extent`, and their product (as a double: no overflow).
glm::dvec3 gridCounts(const glm::vec3& extent, float spacing, double& total) {
  glm::dvec3 n;
  for (int a = 0; a < 3; ++a)
    n[a] = std::max(1.0, std::floor(static_cast<double>(extent[a]) / spacing));
  total = n.x * n.y * n.z;
  return n;
}

float autoSpacing(const glm::vec3& extent, int maxProbes) {
  const float largest = std::max({extent.x, extent.y, extent.z});
  const glm::vec3 e = glm::max(extent, glm::vec3(kFlatAxisShare * largest));
  float spacing = std::cbrt(e.x * e.y * e.z / static_cast<float>(maxProbes));
  double total = 0.0;
  for (gridCounts(extent, spacing, total); total > maxProbes; gridCounts(extent, spacing, total))
    spacing *= kAutoSpacingStep;
  return spacing;
}

struct ProbeStreams {
  std::uint64_t paths, directions;
};

// One probe's rays, paths and coefficients (probes.h).
// Long: one Monte Carlo estimate in order: rays, their hits as path starts, the paths, the sum.
void bakeProbe(const Integrator& integrator, const RayTracer& tracer, ProbeStreams streams,
               int samples, float minDistance, float backfaceLimit, Probe& probe,
               std::uint64_t& rays) {
  const glm::vec3 position = probe.position;
  const float offset = tracer.originOffset(position);
  std::vector<RayTracer::RayHit> hits(static_cast<std::size_t>(samples));
  for (int s = 0; s < samples; ++s) {
    Random rng(streams.directions, static_cast<std::uint64_t>(s));
    hits[s].set(position, std::numeric_limits<float>::infinity(),
                uniformSphereDirection(rng.uniform2()));
    hits[s].ray.tNear = offset;
  }
  tracer.intersect(hits.data(), hits.size(), sizeof(RayTracer::RayHit));
  std::uint64_t shadowRays = 0, pathRays = samples;
  // Each ray's radiance: what its hit emits, plus its albedo x E/pi there from a path
  std::vector<glm::vec3> radiance(hits.size()), albedos(hits.size());
  std::vector<int> pathOf(hits.size(), -1);
  PathBatch batch;
  batch.paths.reserve(hits.size());
  std::vector<ShadowQuery> queries;
  int backfaces = 0;
  float nearest = std::numeric_limits<float>::infinity();
  for (int s = 0; s < samples; ++s) {
    SurfacePoint p;
    bool back = false, bounces = true;
    const bool surface = integrator.freeRayHit(hits[s], p, radiance[s], albedos[s], back, bounces);
    if (hits[s].triangle >= 0) nearest = std::min(nearest, hits[s].ray.tFar);
    backfaces += back ? 1 : 0;
    if (!surface || !bounces || albedos[s] == glm::vec3(0.0f)) continue;
    radiance[s] += albedos[s] * integrator.exact(&p, 1, queries, shadowRays);
    PathState& path = Integrator::startPath(batch, streams.paths, s);
    path.vertex = p;
    pathOf[s] = static_cast<int>(batch.paths.size()) - 1;
  }
  integrator.trace(batch, shadowRays, pathRays);
  // The Monte Carlo sum over the sphere (pdf 1 / 4 pi), then the lights seen straight
  ShCoefficients sh{};
  for (int s = 0; s < samples; ++s) {
    if (pathOf[s] >= 0) {
      const PathSums& sums = batch.paths[static_cast<std::size_t>(pathOf[s])].sums;
      radiance[s] += albedos[s] * (sums.direct + sums.indirect);
    }
    const std::array<float, 9> y = shBasis(hits[s].ray.direction);
    for (int k = 0; k < 9; ++k) sh[k] += radiance[s] * y[k];
  }
  const float weight = 4.0f * kPiF / static_cast<float>(samples);
  for (glm::vec3& c : sh) c *= weight;
  std::vector<std::pair<glm::vec3, glm::vec3>> lights;
  integrator.lightsSeenFrom(position, offset, lights, shadowRays);
  for (const auto& [direction, irradiance] : lights) {
    const std::array<float, 9> y = shBasis(direction);
    for (int k = 0; k < 9; ++k) sh[k] += irradiance * y[k];
  }
  probe.backfaceFraction = static_cast<float>(backfaces) / static_cast<float>(samples);
  probe.nearestSurface = nearest;
  probe.valid = probe.backfaceFraction <= backfaceLimit && nearest >= minDistance;
  probe.sh = probe.valid ? sh : ShCoefficients{};
  rays += shadowRays + pathRays;
}

}  // namespace

std::array<float, 9> shBasis(const glm::vec3& w) {
  const float x = w.x, y = w.y, z = w.z;
  return {0.282095f,
          0.488603f * y,
          0.488603f * z,
          0.488603f * x,
          1.092548f * x * y,
          1.092548f * y * z,
          0.315392f * (3.0f * z * z - 1.0f),
          1.092548f * x * z,
          0.546274f * (x * x - y * y)};
}

glm::vec3 shIrradianceOverPi(const ShCoefficients& sh, const glm::vec3& n) {
  // A_l / pi: 1, 2/3, 1/4.
  constexpr float kBand[9] = {1.0f,  2.0f / 3, 2.0f / 3, 2.0f / 3, 0.25f,
                              0.25f, 0.25f,    0.25f,    0.25f};
  const std::array<float, 9> y = shBasis(n);
  glm::vec3 e(0.0f);
  for (int k = 0; k < 9; ++k) e += kBand[k] * y[k] * sh[k];
  return glm::max(e, glm::vec3(0.0f));
}

ProbeSet placeProbes(const Scene& scene, const ProbeOptions& options) {
  ProbeSet set;
  set.placement = options.placement;
  glm::vec3 lo, hi;
  scene.bounds(lo, hi);
  if (!(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z))
    throw Error(
        fmt::format("{}: no triangles, so no bounds to place light probes in", scene.sourcePath));
  const glm::vec3 extent = hi - lo;
  if (options.placement == ProbePlacement::Points) {
    if (options.points.empty()) throw OptionsError("ProbeOptions::points", "no probe points given");
    for (const glm::vec3& p : options.points) set.probes.push_back({p});
    set.minDistance = options.minDistance >= 0 ? options.minDistance
                                               : kMinDistancePerDiagonal * glm::length(extent);
    return set;
  }
  if (options.placement == ProbePlacement::Grid) {
    if (!(options.spacing > 0) || !std::isfinite(options.spacing))
      throw OptionsError("ProbeOptions::spacing",
                         fmt::format("probe spacing {} is not a positive length", options.spacing));
    set.spacing = options.spacing;
  } else {
    if (options.maxAutoProbes < 1)
      throw OptionsError("ProbeOptions::maxAutoProbes", "must be at least 1");
    set.spacing = glm::length(extent) > 0 ? autoSpacing(extent, options.maxAutoProbes) : 1.0f;
  }
  double total = 0.0;
  const glm::dvec3 n = gridCounts(extent, set.spacing, total);
  if (total > options.maxProbes)
    throw OptionsError("ProbeOptions::spacing",
                       fmt::format("probe spacing {} gives {:.0f} probes, over the limit of {}",
                                   set.spacing, total, options.maxProbes));
  set.counts = glm::ivec3(n);
  set.origin = lo + 0.5f * (extent - glm::vec3(set.counts - 1) * set.spacing);
  for (int k = 0; k < set.counts.z; ++k)
    for (int j = 0; j < set.counts.y; ++j)
      for (int i = 0; i < set.counts.x; ++i)
        set.probes.push_back({set.origin + glm::vec3(i, j, k) * set.spacing});
  set.minDistance =
      options.minDistance >= 0 ? options.minDistance : kMinDistancePerSpacing * set.spacing;
  return set;
}

ProbeSet bakeProbes(const Scene& scene, const ProbeOptions& options,
                    const BakeOptions& bakeOptions) {
  const auto start = std::chrono::steady_clock::now();
  if (options.samples < kMinimumSamples)
    throw OptionsError("ProbeOptions::samples", fmt::format("{} samples per probe: at least {}",
                                                            options.samples, kMinimumSamples));
  if (!(options.backfaceLimit >= 0 && options.backfaceLimit <= 1))
    throw OptionsError("ProbeOptions::backfaceLimit", "must be within [0, 1]");
  checkBakeOptions(bakeOptions);
  ProbeSet set = placeProbes(scene, options);
  set.samples = options.samples;
  std::unique_ptr<tbb::global_control> threadLimit;
  if (bakeOptions.threads > 0)
    threadLimit =
        std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                              static_cast<std::size_t>(bakeOptions.threads));
  BakeOptions integration = bakeOptions;
  integration.directional = false;
  integration.aoDistance = 0.0f;
  RayTracer tracer(scene, /*bake=*/true);
  const Integrator integrator(scene, integration, 1, tracer);
  std::vector<std::uint64_t> rays(set.probes.size(), 0);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, set.probes.size(), 1),
      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const std::uint64_t seed = mix64(bakeOptions.seed ^ mix64(i) ^ kProbeSeedSalt);
          bakeProbe(integrator, tracer, {seed, mix64(seed ^ kDirectionSalt)}, options.samples,
                    set.minDistance, options.backfaceLimit, set.probes[i], rays[i]);
        }
      });
  for (std::size_t i = 0; i < set.probes.size(); ++i) {
    set.invalid += set.probes[i].valid ? 0 : 1;
    set.rays += rays[i];
  }
  set.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return set;
}

namespace {

// The nearest valid probe to `point` (ties to the lower index), or -1.
int nearestValidProbe(const ProbeSet& set, const glm::vec3& point) {
  int best = -1;
  float bestDistance = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < set.probes.size(); ++i) {
    if (!set.probes[i].valid) continue;
    const glm::vec3 d = set.probes[i].position - point;
    const float distance2 = glm::dot(d, d);
    if (distance2 < bestDistance) bestDistance = distance2, best = static_cast<int>(i);
  }
  return best;
}

}  // namespace

ShCoefficients interpolateProbes(const ProbeSet& set, const glm::vec3& point) {
  ShCoefficients out{};
  if (set.counts.x > 0 && set.spacing > 0) {
    // The cell around the point (clamped into the grid) and the point's place in it
    const glm::vec3 g = (point - set.origin) / set.spacing;
    glm::ivec3 base;
    glm::vec3 f;
    for (int a = 0; a < 3; ++a) {
      const float limit = static_cast<float>(std::max(0, set.counts[a] - 1));
      const float c = std::clamp(g[a], 0.0f, limit);
      base[a] = std::min(static_cast<int>(std::floor(c)), std::max(0, set.counts[a] - 2));
      f[a] = set.counts[a] > 1 ? c - static_cast<float>(base[a]) : 0.0f;
    }
    float total = 0.0f;
    for (int corner = 0; corner < 8; ++corner) {
      const glm::ivec3 o((corner & 1), (corner >> 1) & 1, (corner >> 2) & 1);
      const glm::ivec3 c = glm::min(base + o, set.counts - 1);
      const float w =
          (o.x ? f.x : 1.0f - f.x) * (o.y ? f.y : 1.0f - f.y) * (o.z ? f.z : 1.0f - f.z);
      const Probe& p =
          set.probes[static_cast<std::size_t>(c.x + set.counts.x * (c.y + set.counts.y * c.z))];
      if (!p.valid || w <= 0) continue;
      total += w;
      for (int k = 0; k < 9; ++k) out[k] += w * p.sh[k];
    }
    if (total > 0) {
      for (glm::vec3& c : out) c /= total;
      return out;
    }
  }
  const int nearest = nearestValidProbe(set, point);
  if (nearest >= 0) out = set.probes[static_cast<std::size_t>(nearest)].sh;
  return out;
}

}  // namespace lightbake

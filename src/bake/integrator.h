// Light transport for the bake: what a texel's point receives, as E/pi (irradiance over pi,
// linear RGB).
//
// - The exact part: lights without a size, one shadow ray each from every point of the texel.
// - The sampled part: paths from the texel's point, traced as a wavefront (path_batch.h), with
//   next-event estimation at every vertex (lights with a size, emitters, a sky image) combined
//   with the cosine-sampled bounce rays by multiple importance sampling, and Russian roulette.
// - Ambient occlusion: the cosine-weighted share of the hemisphere open within a distance.
//
// Every estimate of a texel draws from the texel's own random streams, so the result does not
// depend on threads, batches or passes.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <lightbake/bake.h>

#include "bake/emitters.h"
#include "bake/path_batch.h"
#include "bake/sky_sampler.h"
#include "bake/surface.h"
#include "core/random.h"
#include "trace/ray_tracer.h"

namespace lightbake {

// Throws OptionsError, naming the BakeOptions field, for options bake() refuses (bake.cpp):
// for those who take the integrator without bake().
void checkBakeOptions(const BakeOptions& options);

class Integrator {
 public:
  // `samples` is the bake's samples per texel (samplesPerTexel): ambient occlusion casts as
  // many rays.
  Integrator(const Scene& scene, const BakeOptions& options, int samples, const RayTracer& tracer);

  // Whether anything gives light: a light, an emissive triangle or a sky.
  bool hasLight() const {
    return !exactLights_.empty() || !sizedLights_.empty() || !emitters_.empty() ||
           options_.skyMap != nullptr || options_.skyRadiance != glm::vec3(0.0f);
  }

  // Whether exact() has anything to add: lights without a size (but mixed ones in a
  // shadow-mask channel, whose direct light the light map leaves out).
  bool hasExactPart() const { return !exactDirectLights_.empty(); }

  // Whether shadowMask() has a channel to fill (BakeOptions::shadowmask and a mixed light).
  bool hasShadowMask() const { return !maskChannels_.empty(); }

  // LightmapPage::shadowMask of a texel: per channel, the share of its light's unshadowed
  // direct irradiance that arrives unoccluded, over the texel's `count` points (one exact ray
  // each for a light without a size; for one with a size, `samples` rays to random points of
  // its disk, from a stream of their own, ray s from points[s mod count]), the light's rays
  // as the light map would cast them; 1 where the light does not reach the texel at all.
  glm::vec4 shadowMask(const SurfacePoint* points, int count, std::uint64_t texelId,
                       std::vector<ShadowQuery>& queries, std::uint64_t& shadowRays) const;

  // The part of E/pi that needs no sampling: lights without a size, one exact ray each from
  // every one of the texel's `count` points, averaged (in order, so the bytes are fixed).
  // With `moments`, also their PathSums::moments (averaged over the points as the light is).
  glm::vec3 exact(const SurfacePoint* points, int count, std::vector<ShadowQuery>& queries,
                  std::uint64_t& shadowRays, glm::vec4* moments = nullptr) const;

  // A path for sample s of a texel, drawing from stream s of the texel's seed; the caller
  // sets its vertex (in place) to the texel's point.
  static PathState& startPath(PathBatch& batch, std::uint64_t texelSeed, int s) {
    return batch.paths.emplace_back(texelSeed, static_cast<std::uint64_t>(s));
  }

  // The seed of a texel's path streams, from the bake's seed and the texel's ID.
  std::uint64_t texelSeed(std::uint64_t texelId) const {
    return mix64(options_.seed ^ mix64(texelId));
  }

  // Traces every path of the batch to its end: each path's estimate of the sampled part of E/pi
  // (sized lights, emitters, sky, bounces; lights without a size at the texel are the exact
  // part) lands in its PathState::sums. Light found from the texel's own point is direct, the
  // rest indirect.
  void trace(PathBatch& batch, std::uint64_t& shadowRays, std::uint64_t& pathRays) const;

  // Ambient occlusion: the cosine-weighted fraction of the hemisphere not blocked within
  // options.aoDistance, from `samples` rays (a stream of its own, apart from the paths'), ray s
  // from points[s mod count] so that a supersampled texel averages over its area.
  float ambientOcclusion(const SurfacePoint* points, int count, std::uint64_t texelId,
                         std::uint64_t& shadowRays) const;

  // Light probes (probes.h): paths from a free point in space rather than a texel.
  // What a ray from a free point along unit w found (hit, traced by the caller): false when it
  // escaped (`emitted` is then the sky's radiance along w) or hit the back of a single-sided face
  // (`back` set, nothing emitted: inside geometry); else true, with `p` set to the hit point on
  // the side the ray arrived from (as a path's next vertex), `emitted` its emission towards the
  // ray, `albedo` its albedo, and `bounces` false where light does not bounce off it
  // (contributeGI). The radiance along -w is then emitted + albedo x (E/pi at p), whose E/pi a
  // path started at p estimates (exact() + trace()).
  bool freeRayHit(const RayTracer::RayHit& hit, SurfacePoint& p, glm::vec3& emitted,
                  glm::vec3& albedo, bool& back, bool& bounces) const;
  // Lights seen straight from a free point: for each light (those with a size taken at their
  // centre) not blocked from `position`, the unit direction to it and the irradiance it gives a
  // surface facing it (lux, not over pi). One exact shadow ray each.
  void lightsSeenFrom(const glm::vec3& position, float originOffset,
                      std::vector<std::pair<glm::vec3, glm::vec3>>& out,
                      std::uint64_t& shadowRays) const;

 private:
  // The per-vertex stages, defined in integrator.cpp and used there only. Those that trace()
  // calls once are forced into its body (GCC inlines a function called once by itself only
  // when it has internal linkage): the wavefront's loops then make no call per path.
  [[gnu::always_inline]] inline void atVertices(PathBatch& b) const;
  [[gnu::always_inline]] inline void bounceDirections(PathBatch& b) const;
  inline void punctual(const SurfacePoint& p, const std::vector<Light>& lights, Random* rng,
                       const glm::vec3& scale, std::uint32_t path, bool direct,
                       std::vector<ShadowQuery>& out) const;
  inline glm::vec2 texcoord0(std::uint32_t t, float b1, float b2) const;
  inline glm::vec3 emission(std::uint32_t t, float b1, float b2) const;
  inline glm::vec3 albedo(std::uint32_t t, float b1, float b2) const;
  [[gnu::always_inline]] inline void emitted(PathBatch& b) const;
  inline glm::vec3 skyRadiance(const glm::vec3& w) const;
  [[gnu::always_inline]] inline void skyLight(PathState& s, std::uint32_t path, bool direct,
                                              std::vector<ShadowQuery>& out) const;
  [[gnu::always_inline]] inline bool shadeHit(PathState& s, const RayTracer::RayHit& hit) const;

  const Scene& scene_;
  const BakeOptions& options_;
  int samples_;    // per texel
  int bounceCap_;  // the most indirect bounces a path makes (bounceCap)
  const RayTracer& tracer_;
  std::vector<TriangleRecord> triangles_;
  Emitters emitters_;
  // The scene's lights with the options' size overrides: those without a size (one exact shadow
  // ray) and those with one (a random point of the light per sample).
  std::vector<Light> exactLights_, sizedLights_;
  // Of those, the ones whose direct light goes into the light map: all but the mixed lights in
  // a shadow-mask channel.
  std::vector<Light> exactDirectLights_, sizedDirectLights_;
  // Per shadow-mask channel, its light (a list of one, as punctual() takes).
  std::vector<std::vector<Light>> maskChannels_;
  SkySampler sky_;  // empty unless the sky is an image
};

}  // namespace lightbake

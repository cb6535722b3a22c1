// The bake: for every covered texel of every page, the light arriving at that bit of surface.
//
// What a texel holds: linear RGB E/pi, irradiance (lux, with glTF's light units) divided by pi,
// so that a renderer's diffuse result is albedo x lightmap + emission (the convention of Unity,
// Godot and Unreal). Light units follow glTF: point and spot intensity
// in candela, directional in lux, emission as radiance (emissiveFactor x
// KHR_materials_emissive_strength). Distances are in metres.
//
// What arrives: direct light from KHR_lights_punctual lights (spot cone and range falloff as
// the spec gives them), with hard shadows, or soft ones from lights with a size; emissive
// triangles as area lights; a sky (constant, or an equirectangular image); and indirect light
// over diffuse bounces (albedo = baseColorFactor x baseColorTexture): by default until Russian
// roulette ends the path (the converged answer, unbiased), or `bounces` of them at most. alphaMode
// MASK surfaces cut shadows and paths alike. Everything but the lights without a size is estimated
// by Monte Carlo (LightmapPage::sampledOverPi); those are exact (one shadow ray per point).
//
// Where a texel is sampled: at its TexelSamples point (raster.h), or at N x N sub-samples with
// `supersample` N, moved out of geometry first when `unocclude` is on.
//
// What throws: OptionsError, naming the BakeOptions field, for options that cannot work (no
// samples, bounces under kUnboundedBounces, a supersample out of 1..16, a non-finite or negative
// distance, budget or sky); CheckFailure when the atlas is not the scene's (a caller's bug).
//
// Determinism: each texel draws from random streams of its own, seeded by `seed` and its
// index, so the bytes are the same for any thread count and, without a time budget, any pass
// size.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <lightbake/pack.h>
#include <lightbake/raster.h>

namespace lightbake {

// BakeOptions::bounces for light transport to convergence: a path goes on until Russian
// roulette ends it (unbiased), kBounceCap bounces at the latest. Roulette keeps a path with the
// probability of its throughput's largest component, so in a closed enclosure of albedo a a
// path makes 1 / (1 - a) bounces on average, and the cap cuts a^(kBounceCap + 1) of the
// converged light: 1e-6 at a = 0.9, 0.13% at 0.95, 7% at 0.98. It binds only where roulette
// cannot end paths: surfaces of albedo 1 all round (glTF's default material, a scene with no
// materials), where a path ends only when it escapes. BakeResult::warnings says so when paths
// run long.
constexpr int kUnboundedBounces = -1;
constexpr int kBounceCap = 128;

// Reported after each pass of samples.
struct BakeProgress {
  int samplesDone = 0, samplesWanted = 0;
  double seconds = 0.0;  // since integration began
};

// Which side of a double-sided material's surface its light map holds (an engine shows the one
// value on both sides).
enum class DoubleSided {
  Auto,   // per chart, the side the scene encloses (bake/sides.h): walls modelled facing out
  Front,  // the side the normal faces, as for single-sided materials
  // Each side its own chart (the scene went through splitDoubleSided, unwrap.h): every chart is
  // baked for the side its normal faces.
  Both,
};

struct BakeOptions {
  // Paths per texel (at least 1), rounded up to whole rounds of sub-samples: see
  // samplesPerTexel.
  int samples = 64;
  // Indirect bounces after direct light at most (0: direct only; N: exactly the first N terms
  // of the series), or kUnboundedBounces: until Russian roulette ends the path (kBounceCap at
  // most), the converged answer.
  int bounces = kUnboundedBounces;
  DoubleSided doubleSided = DoubleSided::Auto;
  glm::vec3 skyRadiance{0.0f};             // constant sky, linear RGB radiance (not negative)
  const EnvironmentMap* skyMap = nullptr;  // sky image instead; not owned
  float skyMapScale = 1.0f;                // multiplies the image's radiance
  // Soft shadows: when not negative, these replace every point/spot light's radius and every
  // directional light's angular diameter from the file.
  float lightRadiusOverride = -1.0f;      // metres
  float sunAngleOverrideDegrees = -1.0f;  // degrees
  // Ambient occlusion within this distance (metres) as a page set of its own; 0: off.
  float aoDistance = 0.0f;
  // Directional light maps (`--directional sh`): per texel, also the L1 of the incoming
  // radiance's luminance over its L0 (LightmapPage::directional), from the same paths.
  // irradianceOverPi is the same either way, to the byte.
  bool directional = false;
  // Shadowmask (`--shadowmask`): the first kShadowMaskChannels lights of mode Mixed (scene.h), in
  // Scene::lights order, get channel 0..3 of the shadow-mask pages (LightmapPage::shadowMask)
  // and their direct light is left out of the light map (their bounced light stays in it);
  // further mixed lights bake as baked ones, with a warning naming them. Off: mixed lights bake
  // as baked, and every output is what it was before the option existed.
  bool shadowmask = false;
  // Supersampling (1..16): each texel is sampled at N x N points spread over its square
  // (TexelSamples' sub-samples) instead of its centre alone, so that a shadow edge crossing a
  // texel reads the lit share of its area. Sample s of a texel starts from sub-sample s mod N^2,
  // and the bake takes samplesPerTexel(options) samples, a multiple of N^2, so that every
  // sub-sample weighs the same. Lights without a size (one exact ray each) and ambient
  // occlusion are averaged over the sub-samples, which costs N^2 shadow rays per light and
  // texel; unocclude casts its 8 short rays from every sub-sample too.
  int supersample = 1;
  std::uint64_t seed = 0;  // of every texel's random streams
  // Move texel samples that lie inside or behind geometry out past the face they are behind
  // before integrating (unocclude.h in src/bake), so walls standing on a floor do not leave
  // black or leaking texels under them.
  bool unocclude = true;
  // Progressive passes: samples are taken in passes (of samplesPerPass; 0: an eighth of
  // `samples`, rounded up to a multiple of supersample^2), stopping early once
  // timeBudgetSeconds (0: none) is spent. A result without a time budget is the same whatever
  // the pass size.
  int samplesPerPass = 0;
  double timeBudgetSeconds = 0.0;                     // seconds of integration
  std::function<void(const BakeProgress&)> progress;  // called on the calling thread
  int threads = 0;  // 0: all cores; the result is the same for any count
  // What the bake, its clean-up and its outputs may take beside what the process holds already
  // (memory.h); 0: defaultMemoryLimit(). bake() checks bakeMemoryEstimate before it allocates.
  std::uint64_t memoryLimit = 0;
};

struct LightmapPage {
  int width = 0, height = 0;
  std::vector<glm::vec3> irradianceOverPi;  // row-major; zero where no triangle touches
  // The part of irradianceOverPi estimated by sampling (bounces, emitters, sky, lights with a
  // size), and so noisy: what a denoiser may smooth. The rest, lights without a size, is exact
  // (one shadow ray each) and stays sharp.
  std::vector<glm::vec3> sampledOverPi;
  std::vector<std::uint8_t> covered;  // 1 where a triangle touches the texel
  // Of the texel's first-vertex path rays, the fraction that hit the back of a single-sided
  // face: high where the sample point lies inside geometry.
  std::vector<float> backfaceFraction;
  // 1 where the texel saw back faces (backfaceFraction > 0) across open space, not from inside
  // geometry: rays along its surface leave in most directions (a ceiling above a panel hung just
  // below it). Such a texel keeps its baked (dark) value. Empty: not judged (every texel that saw
  // back faces may be inside).
  std::vector<std::uint8_t> open;
  // Bit 0: the texel to the right, bit 1: the texel below, is of the same chart and in sight of
  // this one (no geometry between the samples). A filter follows these links only, so it never
  // carries light through a wall standing on a surface whose chart runs under it.
  std::vector<std::uint8_t> links;
  // 1 where the texel is covered and its sample is not inside geometry; set by cleanLightmaps
  // (post.h), empty before.
  std::vector<std::uint8_t> valid;
  std::vector<float> ambientOcclusion;  // 1: open; empty unless BakeOptions::aoDistance
  // With BakeOptions::directional: per texel, r = M1 / M0 of the luminance of the radiance
  // arriving at the texel, where M0 = integral of L over the sphere and M1 = integral of L w
  // (world space): the SH L1 over L0 of the incoming radiance, less their constants
  // (L1_m / L0 = sqrt(3) r_m). |r| <= 1: 1 for light from one direction (r is that direction),
  // 0.5 along the normal for a uniform sky over the texel's hemisphere. Empty otherwise.
  // docs/ALGORITHMS.md "Directional light maps" gives the estimator and the reconstruction.
  std::vector<glm::vec3> directional;
  // With BakeOptions::shadowmask and a mixed light given a channel: per texel, channel c is the
  // unoccluded share of light BakeResult::shadowMaskLights[c]'s direct irradiance at the texel
  // (shadow-ray visibility weighted by the unshadowed irradiance over the texel's points and,
  // for a light with a size, over the light's disk: a soft shadow), 1 where it does not light
  // the texel at all and in channels no light has. Empty otherwise.
  std::vector<glm::vec4> shadowMask;
};

// A shadow-mask page has four channels (R, G, B, A), so four mixed lights at most.
constexpr int kShadowMaskChannels = 4;

struct BakeStats {
  std::uint64_t texels = 0;             // covered texels
  std::uint64_t unoccludedTexels = 0;   // of those, with samples moved out of geometry
  std::uint64_t doubleSidedCharts = 0;  // charts of double-sided materials
  std::uint64_t backCharts = 0;         // of those, baked for their back (DoubleSided::Auto)
  std::uint64_t backSideCharts = 0;     // charts of back sides (DoubleSided::Both)
  int samples = 0;                      // samples per texel taken (fewer than asked if out of time)
  int supersample = 1;                  // sub-samples per texel along each axis
  int bounces = 0;                      // BakeOptions::bounces: a limit, or kUnboundedBounces
  int bounceCap = 0;                    // the most bounces a path could make (bounceCap())
  std::uint64_t shadowRays = 0;         // occlusion rays traced
  std::uint64_t pathRays = 0;           // closest-hit rays traced
  double seconds = 0.0;                 // everything: texel samples, ray-tracing scene, integration
  double integrateSeconds = 0.0;        // the per-texel loops alone
};

struct BakeResult {
  std::vector<LightmapPage> pages;
  // Per chart of the atlas: 1 where the light map holds the back side's light (DoubleSided).
  std::vector<std::uint8_t> chartFromBack;
  std::vector<TexelSamples> samples;  // where each page's texels are, as baked (unoccluded)
  BakeStats stats;
  // With BakeOptions::shadowmask: the Scene::lights index of the light in each shadow-mask
  // channel (shadowMaskChannels), 0 to kShadowMaskChannels of them; empty otherwise.
  std::vector<int> shadowMaskLights;
  // What a user should know of a bake that ran: nothing to bake, nothing that gives light.
  std::vector<std::string> warnings;
};

// The Scene::lights indices that get shadow-mask channels 0, 1, ... under `options` (none
// without BakeOptions::shadowmask): the mixed lights in order, kShadowMaskChannels at most.
// A warning naming each mixed light past those goes to `warnings` when not null.
std::vector<int> shadowMaskChannels(const Scene& scene, const BakeOptions& options,
                                    std::vector<std::string>* warnings = nullptr);

// Irradiance / pi from one punctual light at a point with unit normal `normal`, ignoring
// occlusion. Also gives the direction to the light and its distance (infinite for directional).
glm::vec3 punctualIrradianceOverPi(const Light& light, const glm::vec3& position,
                                   const glm::vec3& normal, glm::vec3& toLight, float& distance);

// The samples per texel a bake with `options` takes: options.samples rounded up to a multiple of
// supersample^2, so that every sub-sample of a texel starts as many paths and each part of the
// texel weighs the same.
int samplesPerTexel(const BakeOptions& options);

// The most indirect bounces a path of a bake with `options` makes: options.bounces, or
// kBounceCap for kUnboundedBounces.
int bounceCap(const BakeOptions& options);

// What a bake of `pageTexels` page texels, `coveredTexels` of them covered, takes at its peak
// through its clean-up (post.h) and encoding (output.h): about 80 bytes a page texel (its
// sums, masks, the filter's copies and the encoded images; 8 more with ambient occlusion) and
// 100 a sample point (supersample^2 a covered texel: position, frame, sums, links). Measured
// within 6% on bakes of 10^6 to 1.7 x 10^7 page texels at supersample 1, 4 and 8
// (docs/ALGORITHMS.md).
std::uint64_t bakeMemoryEstimate(std::uint64_t pageTexels, std::uint64_t coveredTexels,
                                 const BakeOptions& options);

// Throws Error, before any unwrap, when a bake of `scene` at unwrapOptions.texelsPerUnit would
// pass options.memoryLimit even at the least texels its charts can cover (chartTexelsAtLeast,
// pack.h). The message names, as UnwrapOptions::texelsPerUnit, a density at which unwrap and pack
// were run and the bake's estimate for their atlas fits, so that a rerun at it is not refused.
void checkBakeFits(const Scene& scene, const UnwrapOptions& unwrapOptions,
                   const PackOptions& packOptions, const BakeOptions& options);

// Bakes every page of `atlas` (packed from `scene`): samplesPerTexel(options) paths per covered
// texel, fewer when options.timeBudgetSeconds runs out (BakeStats::samples says how many).
// Throws OptionsError for impossible options, CheckFailure for an atlas of another scene, Error
// when bakeMemoryEstimate for the atlas is past options.memoryLimit.
BakeResult bake(const Scene& scene, const Atlas& atlas, const BakeOptions& options = {});

}  // namespace lightbake

// The reference path tracer: the lit view of render() with the light map replaced by the light
// itself, estimated at the point each camera ray sees.
//
// A pixel's supersample x supersample samples of the rasterizer become as many square strata;
// each stratum takes the same number of camera rays, through its centre (render()'s sample
// point: the same surface points, so a comparison measures the light alone) or, with
// ReferenceOptions::jitter, jittered uniformly within it (the mean of a stratum is then the
// box-filtered radiance over it); the pixel is their mean (render()'s box filter). A camera ray
// skips the back faces of single-sided materials (render() culls them), passes alpha MASK cut-outs
// (the ray tracer's filter) and goes on through BLEND surfaces, each layer weighted by its
// base-colour alpha over what lies behind it ("over", front to back: the rasterizer's far-to-near
// composite).
//
// At each surface it meets, the radiance towards the camera is albedo x E/pi + emission: the
// albedo and emission read bilinearly from the full-size textures (where the rasterizer reads
// mip levels: the same for magnified textures; the jitter averages minified ones), and E/pi
// estimated by the bake's own Integrator (src/bake/integrator.h): the exact part for lights without
// a size, and one path (next-event estimation of sized lights, emitters and the sky with multiple
// importance sampling, cosine-sampled bounces, Russian roulette) per camera ray, started at the
// seen point as the bake starts one at a texel's point. So the light is the bake's to the letter
// (units, spot cones and ranges, light sizes, bounce count, sky) and what differs from the
// light-map render is what the light map cannot hold: its texel density, its interpolation,
// clean-up and encoding, and which side of a double-sided surface it lit (the bake lights the
// front; the reference lights the side the camera sees).
#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <lightbake/error.h>
#include <lightbake/render.h>

#include "bake/integrator.h"
#include "bake/path_batch.h"
#include "bake/surface.h"
#include "core/random.h"
#include "core/texture.h"
#include "render/render_internal.h"
#include "trace/ray_tracer.h"

namespace lightbake {
namespace {

using renderer::CameraRays;

// Surfaces a camera ray may pass through (back faces, BLEND layers) before it counts as black.
constexpr int kMaxCameraLayers = 16;
// Paths traced together: as the bake's batches (bake.cpp), enough to overlap their latencies.
constexpr std::size_t kBatchPaths = 1024;
// Mixed into the pixel number before it seeds the pixel's streams, so that a pixel's streams are
// not texel k's of a bake with the same seed.
constexpr std::uint64_t kPixelSeedSalt = 0x9E3779B97F4A7C15ull;
// A pixel's camera-ray jitter draws from stream (sample << kLayerBits | kJitterStream); the path
// of layer k of sample s from stream (s << kLayerBits | k).
constexpr int kLayerBits = 8;
constexpr std::uint64_t kJitterStream = (1u << kLayerBits) - 1;
// Paths per pixel at most: sample << kLayerBits stays within the int of a stream number.
constexpr int kMaxSamplesPerPixel = 1 << 20;

bool hasTexture(const Scene& scene, const TextureRef& ref) {
  return ref.image >= 0 && static_cast<std::size_t>(ref.image) < scene.images.size() &&
         scene.images[static_cast<std::size_t>(ref.image)].width > 0;
}

// A surface a camera ray met: the path that estimates E/pi there, and the constant part of its
// contribution to the stratum (weight x (emission + albedo x exact part)) and the factor of the
// path's sums (weight x albedo).
struct Layer {
  std::uint32_t stratum;  // in the chunk's strata
  glm::vec3 constant, factor;
};

class ReferenceTracer {
 public:
  ReferenceTracer(const Scene& scene, const RenderOptions& options,
                  const ReferenceOptions& reference, const Camera& camera)
      : scene_(scene),
        options_(options),
        lighting_(reference.lighting),
        tracer_(scene),
        integrator_(scene, lighting_, 1, tracer_),
        rays_(camera, options.width * options.supersample, options.height * options.supersample),
        perStratum_(referenceSamplesPerPixel(options, reference) /
                    (options.supersample * options.supersample)),
        jitter_(reference.jitter) {}

  bool hasLight() const { return integrator_.hasLight(); }

  // The mean radiance of every stratum of pixel row y into the grid's rows y x ss .. y x ss +
  // ss - 1 of `values`, and whether any camera ray of it met a surface into `covered`; the
  // share of camera rays that met one per pixel into `hitShare`.
  void traceRow(int y, PathBatch& batch, std::vector<glm::vec3>& values,
                std::vector<std::uint8_t>& covered, std::vector<float>& hitShare) const;

 private:
  // Starts the paths of camera ray `sample` of the given stratum of `pixel` (grid position
  // gx, gy of its stratum's corner): one Layer and one path per surface met.
  int startCameraRay(std::uint64_t pixelSeed, int sample, double gx, double gy,
                     std::uint32_t stratum, PathBatch& batch, std::vector<Layer>& layers) const;
  glm::vec2 texcoord0(std::uint32_t t, const glm::vec3& bary) const;
  glm::vec4 baseColor(const Material& m, glm::vec2 uv) const;

  const Scene& scene_;
  const RenderOptions& options_;
  BakeOptions lighting_;  // the Integrator keeps a reference to it
  RayTracer tracer_;
  Integrator integrator_;
  CameraRays rays_;
  int perStratum_;  // camera rays per stratum
  bool jitter_;     // ReferenceOptions::jitter
};

glm::vec2 ReferenceTracer::texcoord0(std::uint32_t t, const glm::vec3& bary) const {
  const glm::uvec3 v = scene_.triangles[t];
  return bary.x * scene_.texcoords0[v.x] + bary.y * scene_.texcoords0[v.y] +
         bary.z * scene_.texcoords0[v.z];
}

glm::vec4 ReferenceTracer::baseColor(const Material& m, glm::vec2 uv) const {
  glm::vec4 c = m.baseColorFactor;
  if (hasTexture(scene_, m.baseColorTexture))
    c *= sampleSrgbTexture(scene_.images[static_cast<std::size_t>(m.baseColorTexture.image)],
                           m.baseColorTexture, uv);
  return c;
}

int ReferenceTracer::startCameraRay(std::uint64_t pixelSeed, int sample, double gx, double gy,
                                    std::uint32_t stratum, PathBatch& batch,
                                    std::vector<Layer>& layers) const {
  const auto streamBase = static_cast<std::uint64_t>(sample) << kLayerBits;
  glm::vec2 u(0.5f);  // the stratum's centre: render()'s sample
  if (jitter_) u = Random(pixelSeed, streamBase | kJitterStream).uniform2();
  glm::vec3 origin, direction;
  float tNear = 0.0f;
  rays_.at(gx + u.x, gy + u.y, origin, direction, tNear);
  float weight = 1.0f;  // of what lies behind the layers met so far
  int met = 0;
  thread_local std::vector<ShadowQuery> queries;
  std::uint64_t shadowRays = 0;
  for (int pass = 0; pass < kMaxCameraLayers && weight > 0.0f; ++pass) {
    const RayTracer::Hit hit =
        tracer_.intersect(origin, direction, tNear, std::numeric_limits<float>::infinity());
    if (hit.triangle < 0) break;
    const auto t = static_cast<std::uint32_t>(hit.triangle);
    const glm::vec3 bary(1.0f - hit.barycentric.x - hit.barycentric.y, hit.barycentric.x,
                         hit.barycentric.y);
    const glm::uvec3 v = scene_.triangles[t];
    const glm::vec3 position = bary.x * scene_.positions[v.x] + bary.y * scene_.positions[v.y] +
                               bary.z * scene_.positions[v.z];
    // The next surface along the ray lies past this one.
    tNear = hit.distance + tracer_.originOffset(position);
    const Material& m = scene_.materials[scene_.triangleMaterial[t]];
    glm::vec3 geometric = glm::normalize(glm::cross(scene_.positions[v.y] - scene_.positions[v.x],
                                                    scene_.positions[v.z] - scene_.positions[v.x]));
    const bool seesBack = glm::dot(geometric, direction) > 0.0f;
    if (seesBack && !m.doubleSided) continue;  // culled, as render() culls it
    const glm::vec2 uv = texcoord0(t, bary);
    const glm::vec4 base = baseColor(m, uv);
    const float alpha = m.alphaMode == AlphaMode::Blend ? std::clamp(base.a, 0.0f, 1.0f) : 1.0f;
    const float layerWeight = weight * alpha;
    weight -= layerWeight;
    if (!(layerWeight > 0.0f)) continue;
    // The shading normal as texel samples make it: interpolated, mirrored in front of the face;
    // both normals turned to the side the camera sees.
    const glm::vec3 interpolated =
        bary.x * scene_.normals[v.x] + bary.y * scene_.normals[v.y] + bary.z * scene_.normals[v.z];
    const float length = glm::length(interpolated);
    glm::vec3 normal = length > 0 ? interpolated / length : geometric;
    if (const float behind = glm::dot(normal, geometric); behind < 0)
      normal -= 2.0f * behind * geometric;
    if (seesBack) geometric = -geometric, normal = -normal;
    glm::vec3 emission = m.emission();
    if (emission != glm::vec3(0.0f) && hasTexture(scene_, m.emissiveTexture))
      emission *= glm::vec3(sampleSrgbTexture(
          scene_.images[static_cast<std::size_t>(m.emissiveTexture.image)], m.emissiveTexture, uv));
    PathState& path = Integrator::startPath(batch, pixelSeed, static_cast<int>(streamBase | met));
    setSurfacePoint(path.vertex, tracer_, position, normal, geometric, t);
    const glm::vec3 exact = integrator_.hasExactPart()
                                ? integrator_.exact(&path.vertex, 1, queries, shadowRays)
                                : glm::vec3(0.0f);
    const glm::vec3 albedo(base);
    layers.push_back({stratum, layerWeight * (emission + albedo * exact), layerWeight * albedo});
    ++met;
  }
  return met;
}

void ReferenceTracer::traceRow(int y, PathBatch& batch, std::vector<glm::vec3>& values,
                               std::vector<std::uint8_t>& covered,
                               std::vector<float>& hitShare) const {
  const int ss = options_.supersample, width = options_.width, gridWidth = width * ss;
  const int strataPerPixel = ss * ss;
  std::vector<glm::dvec3> sums(static_cast<std::size_t>(width) * strataPerPixel, glm::dvec3(0.0));
  std::vector<int> hits(sums.size(), 0);
  std::vector<Layer> layers;
  // Adds the traced batch's paths to their strata, in the order they were started.
  auto flush = [&] {
    std::uint64_t shadowRays = 0, pathRays = 0;
    if (!batch.paths.empty()) integrator_.trace(batch, shadowRays, pathRays);
    for (std::size_t k = 0; k < layers.size(); ++k) {
      const PathSums& s = batch.paths[k].sums;
      sums[layers[k].stratum] +=
          glm::dvec3(layers[k].constant + layers[k].factor * (s.direct + s.indirect));
    }
    batch.paths.clear();
    layers.clear();
  };
  batch.paths.clear();
  for (int x = 0; x < width; ++x) {
    const std::uint64_t pixel = static_cast<std::uint64_t>(y) * width + x;
    const std::uint64_t seed = integrator_.texelSeed(pixel ^ kPixelSeedSalt);
    int sample = 0;
    for (int sy = 0; sy < ss; ++sy)
      for (int sx = 0; sx < ss; ++sx) {
        const auto stratum = static_cast<std::uint32_t>(x * strataPerPixel + sy * ss + sx);
        for (int k = 0; k < perStratum_; ++k, ++sample) {
          if (startCameraRay(seed, sample, x * ss + sx, y * ss + sy, stratum, batch, layers) > 0)
            ++hits[stratum];
          if (batch.paths.size() >= kBatchPaths) flush();
        }
      }
  }
  flush();
  for (int x = 0; x < width; ++x) {
    int pixelHits = 0;
    for (int sy = 0; sy < ss; ++sy)
      for (int sx = 0; sx < ss; ++sx) {
        const std::size_t stratum = static_cast<std::size_t>(x * strataPerPixel + sy * ss + sx);
        const std::size_t s = static_cast<std::size_t>(y * ss + sy) * gridWidth + x * ss + sx;
        values[s] = glm::vec3(sums[stratum] / static_cast<double>(perStratum_));
        covered[s] = hits[stratum] > 0 ? 1 : 0;
        pixelHits += hits[stratum];
      }
    hitShare[static_cast<std::size_t>(y) * width + x] =
        static_cast<float>(pixelHits) / static_cast<float>(perStratum_ * strataPerPixel);
  }
}

RenderResult referenceInArena(const Scene& scene, const RenderOptions& options,
                              const ReferenceOptions& reference) {
  RenderResult result;
  result.width = options.width;
  result.height = options.height;
  renderer::chooseRenderCamera(scene, options, result);
  std::vector<std::string> unused;  // the shader's notes on light maps, which are not read here
  const renderer::Shader shader(scene, options, unused);
  const ReferenceTracer tracer(scene, options, reference, result.camera);
  if (!tracer.hasLight())
    result.warnings.push_back(
        "nothing gives light (no lights, no emissive surfaces, no sky): only emission shows");

  const int ss = options.supersample;
  const std::size_t gridSamples =
      static_cast<std::size_t>(options.width) * ss * static_cast<std::size_t>(options.height) * ss;
  std::vector<glm::vec3> values(gridSamples, glm::vec3(0.0f));
  std::vector<std::uint8_t> covered(gridSamples, 0);
  std::vector<float> hitShare(static_cast<std::size_t>(options.width) * options.height, 0.0f);
  tbb::enumerable_thread_specific<PathBatch> batches;
  // A row per task: each pixel's value depends on its own streams alone.
  tbb::parallel_for(0, options.height, [&](int y) {
    const TracingFloatMode floatMode;
    tracer.traceRow(y, batches.local(), values, covered, hitShare);
  });
  result.exposure = options.exposure;
  if (options.autoExposure)
    result.exposure =
        renderer::autoExposure(values, covered, options.width * ss, options.height * ss);
  renderer::resolveSamples(values, covered, ss, shader, std::exp2(result.exposure), result);
  // resolveSamples counts a stratum as covered or not; the share of camera rays is finer.
  result.coverage = std::move(hitShare);
  return result;
}

}  // namespace

int referenceSamplesPerPixel(const RenderOptions& options, const ReferenceOptions& reference) {
  const int strata = options.supersample * options.supersample;
  return strata > 0 ? (reference.samples + strata - 1) / strata * strata : reference.samples;
}

RenderResult renderReference(const Scene& scene, const RenderOptions& requested,
                             const ReferenceOptions& reference) {
  const RenderOptions options = renderer::checkedRenderOptions(scene, requested);
  if (options.view != RenderView::Lit)
    throw OptionsError("RenderOptions::view",
                       "the reference path tracer draws the lit view only (RenderOptions::view)");
  if (reference.samples < 1 || reference.samples > kMaxSamplesPerPixel)
    throw OptionsError("ReferenceOptions::samples",
                       fmt::format("ReferenceOptions::samples is {}; it must be from 1 to {}",
                                   reference.samples, kMaxSamplesPerPixel));
  checkBakeOptions(reference.lighting);
  if (options.threads > 0) {
    tbb::task_arena arena(options.threads);
    return arena.execute([&] { return referenceInArena(scene, options, reference); });
  }
  return referenceInArena(scene, options, reference);
}

}  // namespace lightbake

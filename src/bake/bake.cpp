// Light transport: punctual lights (one shadow ray each), emissive triangles by next-event
// estimation, a constant sky, and indirect light by path tracing with cosine-sampled bounces.
#include <lightbake/bake.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <lightbake/error.h>

#include "bake/texel_links.h"
#include "bake/unocclude.h"
#include "core/random.h"
#include "core/texture.h"
#include "sky_sampler.h"
#include "trace/ray_tracer.h"

namespace lightbake {

namespace {
constexpr float kInvPi = 0.318309886183790671538f;
}

glm::vec3 punctualIrradianceOverPi(const Light& light, const glm::vec3& position,
                                   const glm::vec3& normal, glm::vec3& toLight, float& distance) {
  glm::vec3 received(0.0f);  // irradiance on a surface facing the light
  if (light.type == LightType::Directional) {
    toLight = -light.direction;
    distance = std::numeric_limits<float>::infinity();
    received = light.color * light.intensity;  // lux
  } else {
    const glm::vec3 d = light.position - position;
    distance = glm::length(d);
    if (!(distance > 0)) return glm::vec3(0.0f);
    toLight = d / distance;
    // KHR_lights_punctual's recommended range falloff on top of the inverse square law.
    float attenuation = 1.0f / (distance * distance);
    if (light.rangeMetres > 0) {
      const float r = distance / light.rangeMetres;
      attenuation *= std::clamp(1.0f - r * r * r * r, 0.0f, 1.0f);
    }
    if (light.type == LightType::Spot) {
      // KHR_lights_punctual: smooth falloff between the cone angles, squared.
      const float cosOuter = std::cos(light.outerConeAngle);
      const float cosInner = std::cos(light.innerConeAngle);
      const float scale = 1.0f / std::max(0.001f, cosInner - cosOuter);
      const float offset = -cosOuter * scale;
      const float cd = glm::dot(light.direction, -toLight);
      const float angular = std::clamp(cd * scale + offset, 0.0f, 1.0f);
      attenuation *= angular * angular;
    }
    received = light.color * light.intensity * attenuation;  // candela / m^2 = lux
  }
  const float cosine = glm::dot(normal, toLight);
  return cosine > 0 ? received * (cosine * kInvPi) : glm::vec3(0.0f);
}

namespace {

// Emissive triangles, picked in proportion to their power with Vose's alias method.
class Emitters {
 public:
  explicit Emitters(const Scene& scene) {
    std::vector<double> power;
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
      if (scene.triangleDegenerate[t]) continue;
      const Material& m = scene.materials[scene.triangleMaterial[t]];
      const glm::vec3 e = m.emission();
      const double luminance = 0.2126 * e.r + 0.7152 * e.g + 0.0722 * e.b;
      if (!(luminance > 0)) continue;
      const glm::uvec3 v = scene.triangles[t];
      const double area =
          0.5 * glm::length(glm::cross(glm::dvec3(scene.positions[v.y] - scene.positions[v.x]),
                                       glm::dvec3(scene.positions[v.z] - scene.positions[v.x])));
      triangles_.push_back(static_cast<std::uint32_t>(t));
      areas_.push_back(static_cast<float>(area));
      power.push_back(luminance * area * (m.doubleSided ? 2.0 : 1.0));
    }
    const std::size_t n = power.size();
    probability_.resize(n);
    alias_.resize(n);
    threshold_.resize(n);
    double total = 0.0;
    for (double p : power) total += p;
    std::vector<double> scaled(n);
    std::vector<std::size_t> small, large;
    for (std::size_t i = 0; i < n; ++i) {
      probability_[i] = static_cast<float>(power[i] / total);
      scaled[i] = power[i] / total * static_cast<double>(n);
      (scaled[i] < 1.0 ? small : large).push_back(i);
    }
    while (!small.empty() && !large.empty()) {
      const std::size_t s = small.back(), l = large.back();
      small.pop_back();
      threshold_[s] = static_cast<float>(scaled[s]);
      alias_[s] = static_cast<std::uint32_t>(l);
      scaled[l] -= 1.0 - scaled[s];
      if (scaled[l] < 1.0) {
        large.pop_back();
        small.push_back(l);
      }
    }
    for (std::size_t i : large) threshold_[i] = 1.0f, alias_[i] = static_cast<std::uint32_t>(i);
    for (std::size_t i : small) threshold_[i] = 1.0f, alias_[i] = static_cast<std::uint32_t>(i);
  }

  bool empty() const { return triangles_.empty(); }

  // An emitter (index into the table) and its probability.
  std::size_t pick(float u1, float u2) const {
    const std::size_t n = triangles_.size();
    const std::size_t i = std::min(n - 1, static_cast<std::size_t>(u1 * static_cast<float>(n)));
    return u2 < threshold_[i] ? i : alias_[i];
  }
  std::uint32_t triangle(std::size_t i) const { return triangles_[i]; }
  // Probability density (per unit area) of next-event estimation picking a point of Scene
  // triangle t; 0 for a triangle that does not emit.
  float areaPdf(std::uint32_t t) const {
    const auto it = std::lower_bound(triangles_.begin(), triangles_.end(), t);
    if (it == triangles_.end() || *it != t) return 0.0f;
    const auto i = static_cast<std::size_t>(it - triangles_.begin());
    return probability_[i] / areas_[i];
  }
  float probability(std::size_t i) const { return probability_[i]; }
  float area(std::size_t i) const { return areas_[i]; }

 private:
  std::vector<std::uint32_t> triangles_;
  std::vector<float> areas_, probability_, threshold_;
  std::vector<std::uint32_t> alias_;
};

struct SurfacePoint {
  glm::vec3 position, normal, geometricNormal;  // normals unit, on the side light arrives from
  glm::vec2 uv0;
  std::uint32_t triangle;
};

glm::vec3 orthogonal(const glm::vec3& n) {
  return std::abs(n.x) > 0.5f ? glm::vec3(-n.y, n.x, 0.0f) : glm::vec3(0.0f, -n.z, n.y);
}

// Cosine-distributed direction around unit `n`, in the branchless orthonormal basis of Duff et
// al. 2017 ("Building an Orthonormal Basis, Revisited"), which needs no normalization.
glm::vec3 cosineDirection(const glm::vec3& n, float u1, float u2) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z), b = n.x * n.y * a;
  const glm::vec3 t(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
  const glm::vec3 s(b, sign + n.y * n.y * a, -n.y);
  const float r = std::sqrt(u1), phi = 6.28318530717958647692f * u2;
  return t * (r * std::cos(phi)) + s * (r * std::sin(phi)) +
         n * std::sqrt(std::max(0.0f, 1.0f - u1));
}

// What a texel's paths add up to.
struct PathSums {
  glm::vec3 direct{0.0f};    // light arriving straight from a light, an emitter or the sky
  glm::vec3 indirect{0.0f};  // light that bounced at least once on the way
  std::uint32_t backfaceHits = 0, firstRays = 0;  // first-vertex rays, and those seeing a back face
};

class Integrator {
 public:
  Integrator(const Scene& scene, const BakeOptions& options, const RayTracer& tracer)
      : scene_(scene),
        options_(options),
        tracer_(tracer),
        emitters_(scene),
        lights_(scene.lights),
        sky_(options.skyMap ? SkySampler(*options.skyMap) : SkySampler(EnvironmentMap{})) {
    faceNormals_.resize(scene.triangles.size(), glm::vec3(0.0f, 0.0f, 1.0f));
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
      const glm::uvec3 v = scene.triangles[t];
      const glm::vec3 n = glm::cross(scene.positions[v.y] - scene.positions[v.x],
                                     scene.positions[v.z] - scene.positions[v.x]);
      if (glm::length(n) > 0) faceNormals_[t] = glm::normalize(n);
    }
    for (Light& light : lights_) {
      if (options.lightRadiusOverride >= 0) light.radiusMetres = options.lightRadiusOverride;
      if (options.sunAngleOverrideDegrees >= 0)
        light.angularDiameterRadians = options.sunAngleOverrideDegrees * 3.14159265358979f / 180.0f;
    }
  }

  // The part of E/pi that needs no sampling: lights without a size, one exact ray each from
  // every one of the texel's `count` points, averaged (in order, so the bytes are fixed).
  glm::vec3 exact(const SurfacePoint* points, int count, std::uint64_t& shadowRays) const {
    glm::vec3 sum(0.0f);
    for (int k = 0; k < count; ++k)
      sum += punctual(points[k], shadowRays, /*sized=*/false, nullptr);
    return count == 1 ? sum : sum / static_cast<float>(count);
  }

  // Adds samples [first, last) of the sampled part (sized lights, emitters, sky, bounces) to
  // `sum`, one at a time. Sample s always draws from stream s of the texel and starts from
  // points[s mod count] (a supersampled texel's sub-samples in turn), so passes of any size add
  // up to the same bytes.
  void addSamples(const SurfacePoint* points, int count, std::uint64_t texelId, int first, int last,
                  PathSums& sums, std::uint64_t& shadowRays, std::uint64_t& pathRays) const {
    for (int s = first; s < last; ++s) {
      const SurfacePoint& p = points[s % count];
      Pcg32 rng(mix64(options_.seed ^ mix64(texelId)), static_cast<std::uint64_t>(s));
      sums.direct += punctual(p, shadowRays, /*sized=*/true, &rng);
      path(p, rng, sums, shadowRays, pathRays);
    }
  }

  // Ambient occlusion: the cosine-weighted fraction of the hemisphere not blocked within
  // options.aoDistance, from options.samples rays (a stream of its own, apart from the paths),
  // ray s from points[s mod count] so that a supersampled texel averages over its area.
  float ambientOcclusion(const SurfacePoint* points, int count, std::uint64_t texelId,
                         std::uint64_t& shadowRays) const {
    Pcg32 rng(mix64(options_.seed ^ mix64(texelId) ^ 0xA0A0A0A0ull), 0x5EEDull);
    int open = 0, cast = 0;
    for (int s = 0; s < options_.samples; ++s) {
      const SurfacePoint& p = points[s % count];
      const glm::vec3 w = cosineDirection(p.normal, rng.uniform(), rng.uniform());
      if (glm::dot(w, p.geometricNormal) <= 0) continue;  // below the surface: not a direction
      ++cast;
      ++shadowRays;
      const float offset = tracer_.originOffset(p.position);
      if (!tracer_.occluded(p.position + offset * p.geometricNormal, w, 0.0f, options_.aoDistance))
        ++open;
    }
    return cast > 0 ? static_cast<float>(open) / static_cast<float>(cast) : 1.0f;
  }

 private:
  // Punctual light at p. Lights without a size get one exact shadow ray (`sized` false); lights
  // with one get one shadow ray to a random point of the light (`sized` true, needs `rng`), so
  // averaging over samples gives the soft shadow.
  glm::vec3 punctual(const SurfacePoint& p, std::uint64_t& rays, bool sized, Pcg32* rng) const {
    glm::vec3 sum(0.0f);
    const float offset = tracer_.originOffset(p.position);
    const glm::vec3 origin = p.position + offset * p.geometricNormal;
    for (const Light& light : lights_) {
      const bool hasSize = light.type == LightType::Directional ? light.angularDiameterRadians > 0
                                                                : light.radiusMetres > 0;
      if (hasSize != sized) continue;
      glm::vec3 toLight;
      float distance;
      const glm::vec3 e = punctualIrradianceOverPi(light, p.position, p.normal, toLight, distance);
      if (e == glm::vec3(0.0f) || glm::dot(p.geometricNormal, toLight) <= 0) continue;
      glm::vec3 direction = toLight;
      float tFar =
          std::isinf(distance) ? std::numeric_limits<float>::infinity() : distance * (1.0f - 1e-4f);
      if (sized) {
        // A point of a disk facing p: of the light's radius at its distance, or of the sun's
        // angular radius at unit distance.
        const float r = std::sqrt(rng->uniform()), phi = 6.28318530717958647692f * rng->uniform();
        const glm::vec3 t = glm::normalize(orthogonal(toLight)), b = glm::cross(toLight, t);
        const glm::vec3 onDisk = t * (r * std::cos(phi)) + b * (r * std::sin(phi));
        if (light.type == LightType::Directional) {
          direction =
              glm::normalize(toLight + onDisk * std::tan(0.5f * light.angularDiameterRadians));
        } else {
          const glm::vec3 target = light.position + onDisk * light.radiusMetres;
          const glm::vec3 d = target - origin;
          const float length = glm::length(d);
          direction = d / length;
          tFar = length * (1.0f - 1e-4f);
        }
        if (glm::dot(direction, p.geometricNormal) <= 0) continue;
      }
      ++rays;
      if (!tracer_.occluded(origin, direction, 0.0f, tFar)) sum += e;
    }
    return sum;
  }

  // Emitted radiance of triangle t at texture coordinate uv.
  glm::vec3 emission(std::uint32_t t, const glm::vec2& uv) const {
    const Material& m = scene_.materials[scene_.triangleMaterial[t]];
    glm::vec3 radiance = m.emission();
    if (m.emissiveTexture.image >= 0)
      radiance *= glm::vec3(sampleSrgbTexture(
          scene_.images[static_cast<std::size_t>(m.emissiveTexture.image)], m.emissiveTexture, uv));
    return radiance;
  }

  // One next-event estimate of E/pi from emissive triangles, weighted by multiple importance
  // sampling (balance heuristic) against the cosine-sampled ray that could hit the same point.
  glm::vec3 emitted(const SurfacePoint& p, Pcg32& rng, std::uint64_t& rays) const {
    if (emitters_.empty()) return glm::vec3(0.0f);
    const std::size_t e = emitters_.pick(rng.uniform(), rng.uniform());
    const std::uint32_t t = emitters_.triangle(e);
    if (t == p.triangle) return glm::vec3(0.0f);
    float a = rng.uniform(), b = rng.uniform();
    if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
    const glm::uvec3 v = scene_.triangles[t];
    const glm::vec3 q = scene_.positions[v.x] * (1.0f - a - b) + scene_.positions[v.y] * a +
                        scene_.positions[v.z] * b;
    const glm::vec3& nq = faceNormals_[t];
    const glm::vec3 d = q - p.position;
    const float distance2 = glm::dot(d, d);
    if (!(distance2 > 0)) return glm::vec3(0.0f);
    const float distance = std::sqrt(distance2);
    const glm::vec3 w = d / distance;
    const float cosP = glm::dot(p.normal, w);
    const Material& m = scene_.materials[scene_.triangleMaterial[t]];
    float cosQ = -glm::dot(nq, w);
    if (m.doubleSided) cosQ = std::abs(cosQ);
    if (cosP <= 0 || cosQ <= 0 || glm::dot(p.geometricNormal, w) <= 0) return glm::vec3(0.0f);
    ++rays;
    // The shadow ray runs from the lifted origin to just short of q: short by the same kind of
    // offset at q, so that the emitter itself does not count as in the way.
    const glm::vec3 origin = p.position + tracer_.originOffset(p.position) * p.geometricNormal;
    const glm::vec3 toQ = q - origin;
    const float reach = glm::length(toQ);
    const float tFar = reach - std::max(tracer_.originOffset(q), 1e-4f * reach);
    if (tFar > 0 && tracer_.occluded(origin, toQ / reach, 0.0f, tFar)) return glm::vec3(0.0f);
    const glm::vec2 uv = scene_.texcoords0[v.x] * (1.0f - a - b) + scene_.texcoords0[v.y] * a +
                         scene_.texcoords0[v.z] * b;
    const float pdfArea = emitters_.probability(e) / emitters_.area(e);
    const float pdfLight = pdfArea * distance2 / cosQ;  // per solid angle
    const float pdfCosine = cosP * kInvPi;
    const float weight = pdfLight / (pdfLight + pdfCosine);
    return emission(t, uv) * (weight * cosP * cosQ / (distance2 * pdfArea) * kInvPi);
  }

  glm::vec3 skyRadiance(const glm::vec3& w) const {
    return options_.skyMap ? options_.skyMapScale * options_.skyMap->lookup(w)
                           : options_.skyRadiance;
  }

  // One next-event estimate of E/pi from a sky image, its directions drawn in proportion to its
  // radiance, weighted by the balance heuristic against the cosine-sampled ray. A constant sky
  // needs none: cosine sampling is already exact for it but for visibility.
  glm::vec3 skyLight(const SurfacePoint& p, Pcg32& rng, std::uint64_t& rays) const {
    if (sky_.empty()) return glm::vec3(0.0f);
    float pdfSky = 0.0f;
    const glm::vec3 w = sky_.sample(rng.uniform(), rng.uniform(), pdfSky);
    const float cosP = glm::dot(p.normal, w);
    if (!(pdfSky > 0) || cosP <= 0 || glm::dot(p.geometricNormal, w) <= 0) return glm::vec3(0.0f);
    ++rays;
    const glm::vec3 origin = p.position + tracer_.originOffset(p.position) * p.geometricNormal;
    if (tracer_.occluded(origin, w, 0.0f, std::numeric_limits<float>::infinity()))
      return glm::vec3(0.0f);
    // (L cos / pi) / pdfSky x pdfSky / (pdfSky + pdfCosine)
    return skyRadiance(w) * (cosP * kInvPi / (pdfSky + cosP * kInvPi));
  }

  glm::vec3 albedo(std::uint32_t t, const glm::vec2& uv) const {
    const Material& m = scene_.materials[scene_.triangleMaterial[t]];
    glm::vec3 c(m.baseColorFactor);
    if (m.baseColorTexture.image >= 0)
      c *= glm::vec3(
          sampleSrgbTexture(scene_.images[static_cast<std::size_t>(m.baseColorTexture.image)],
                            m.baseColorTexture, uv));
    return glm::clamp(c, glm::vec3(0.0f), glm::vec3(1.0f));
  }

  // One path's estimate of E/pi from emitters, sky and bounces, added to `sums` (punctual light
  // at the first vertex is added by the caller; at later vertices it is part of the path). Light
  // found at the first vertex is direct, the rest indirect.
  void path(const SurfacePoint& start, Pcg32& rng, PathSums& sums, std::uint64_t& shadowRays,
            std::uint64_t& pathRays) const {
    sums.direct += emitted(start, rng, shadowRays) + skyLight(start, rng, shadowRays);
    glm::vec3 throughput(1.0f);
    SurfacePoint p = start;
    for (int bounce = 0;; ++bounce) {
      // Cosine sampling makes the estimator of E/pi the incoming radiance itself.
      const glm::vec3 w = cosineDirection(p.normal, rng.uniform(), rng.uniform());
      if (glm::dot(w, p.geometricNormal) <= 0) break;  // below the surface: no light
      const float offset = tracer_.originOffset(p.position);
      ++pathRays;
      const RayTracer::Hit hit = tracer_.intersect(p.position + offset * p.geometricNormal, w, 0.0f,
                                                   std::numeric_limits<float>::infinity());
      if (bounce == 0) {
        // Texel validity: a sample point inside geometry sees the back of single-sided faces.
        ++sums.firstRays;
        if (hit.triangle >= 0) {
          const auto t = static_cast<std::uint32_t>(hit.triangle);
          if (glm::dot(faceNormals_[t], w) > 0 &&
              !scene_.materials[scene_.triangleMaterial[t]].doubleSided)
            ++sums.backfaceHits;
        }
      }
      if (hit.triangle < 0) {
        // With a sky image, weighted against its next-event estimate (balance heuristic).
        float weight = 1.0f;
        if (!sky_.empty()) {
          const float pdfCosine = glm::dot(p.normal, w) * kInvPi;
          weight = pdfCosine / (pdfCosine + sky_.pdf(w));
        }
        (bounce == 0 ? sums.direct : sums.indirect) += throughput * skyRadiance(w) * weight;
        break;
      }
      const auto t = static_cast<std::uint32_t>(hit.triangle);
      const glm::uvec3 v = scene_.triangles[t];
      const float b1 = hit.barycentric.x, b2 = hit.barycentric.y, b0 = 1.0f - b1 - b2;
      // An emitter hit by the cosine-sampled ray: its light, weighted against next-event
      // estimation's chance of sampling the same point (balance heuristic). This is direct
      // light at p, so it counts whatever the bounce limit.
      if (const float pdfArea = emitters_.areaPdf(t); pdfArea > 0) {
        const Material& m = scene_.materials[scene_.triangleMaterial[t]];
        float cosQ = -glm::dot(faceNormals_[t], w);
        if (m.doubleSided) cosQ = std::abs(cosQ);
        if (cosQ > 0) {
          const float pdfLight = pdfArea * hit.distance * hit.distance / cosQ;
          const float pdfCosine = glm::dot(p.normal, w) * kInvPi;
          const glm::vec2 uv = scene_.texcoords0[v.x] * b0 + scene_.texcoords0[v.y] * b1 +
                               scene_.texcoords0[v.z] * b2;
          (bounce == 0 ? sums.direct : sums.indirect) +=
              throughput * emission(t, uv) * (pdfCosine / (pdfCosine + pdfLight));
        }
      }
      if (bounce >= options_.bounces) break;
      // The surface seen: its light towards us is albedo x (E/pi there).
      SurfacePoint x;
      x.triangle = t;
      x.position =
          scene_.positions[v.x] * b0 + scene_.positions[v.y] * b1 + scene_.positions[v.z] * b2;
      x.geometricNormal = faceNormals_[t];
      x.normal = glm::normalize(scene_.normals[v.x] * b0 + scene_.normals[v.y] * b1 +
                                scene_.normals[v.z] * b2);
      x.uv0 =
          scene_.texcoords0[v.x] * b0 + scene_.texcoords0[v.y] * b1 + scene_.texcoords0[v.z] * b2;
      // A shading normal behind its face, mirrored to the front (as texel samples are).
      if (const float behind = glm::dot(x.normal, x.geometricNormal); behind < 0)
        x.normal -= 2.0f * behind * x.geometricNormal;
      if (glm::dot(x.geometricNormal, w) > 0) {  // we see its back
        if (!scene_.materials[scene_.triangleMaterial[t]].doubleSided) break;
        x.geometricNormal = -x.geometricNormal;
        x.normal = -x.normal;
      }
      throughput *= albedo(t, x.uv0);
      // Russian roulette after the second bounce keeps long paths cheap and unbiased.
      if (bounce >= 2) {
        const float keep =
            std::clamp(std::max({throughput.r, throughput.g, throughput.b}), 0.05f, 1.0f);
        if (rng.uniform() >= keep) break;
        throughput /= keep;
      }
      sums.indirect += throughput * (punctual(x, shadowRays, false, nullptr) +
                                     punctual(x, shadowRays, true, &rng) +
                                     emitted(x, rng, shadowRays) + skyLight(x, rng, shadowRays));
      p = x;
    }
  }

  const Scene& scene_;
  const BakeOptions& options_;
  const RayTracer& tracer_;
  Emitters emitters_;
  std::vector<Light> lights_;           // the scene's, with the options' size overrides
  std::vector<glm::vec3> faceNormals_;  // unit geometric normal per triangle
  SkySampler sky_;                      // empty unless the sky is an image
};

}  // namespace

BakeResult bake(const Scene& scene, const Atlas& atlas, const BakeOptions& options) {
  if (options.samples < 1 || options.bounces < 0)
    throw Error("bake: samples must be at least 1 and bounces at least 0");
  if (options.supersample < 1 || options.supersample > 16)
    throw Error("bake: supersample must be from 1 to 16");
  if (!(options.aoDistance >= 0))
    throw Error("bake: the ambient-occlusion distance must be 0 (off) or positive");
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<tbb::global_control> threadLimit;
  if (options.threads > 0)
    threadLimit = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(options.threads));

  BakeResult result;
  result.samples = rasterizeTexels(scene, atlas, options.supersample);
  RayTracer tracer(scene);
  if (options.unocclude)
    result.stats.unoccludedTexels = unoccludeTexels(scene, atlas, tracer, result.samples);
  const std::vector<TexelSamples>& samples = result.samples;
  std::vector<std::vector<std::uint8_t>> links = linkTexels(atlas, tracer, samples);
  if (options.recordRays) tracer.startRecording();
  const Integrator integrator(scene, options, tracer);
  std::atomic<std::uint64_t> shadowRays{0}, pathRays{0};
  const auto integrateStart = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - integrateStart).count();
  };
  // Covered texels, each with its sample point and a texel ID unique over all pages.
  struct Texel {
    std::uint32_t page, index;
    std::uint64_t id;
  };
  std::vector<Texel> texels;
  std::uint64_t firstId = 0;
  for (std::uint32_t p = 0; p < samples.size(); ++p) {
    const TexelSamples& s = samples[p];
    LightmapPage page;
    page.width = s.width;
    page.height = s.height;
    page.irradianceOverPi.assign(s.triangle.size(), glm::vec3(0.0f));
    page.covered.assign(s.triangle.size(), 0);
    page.sampledOverPi.assign(s.triangle.size(), glm::vec3(0.0f));
    page.backfaceFraction.assign(s.triangle.size(), 0.0f);
    page.links = std::move(links[p]);
    if (options.aoDistance > 0) page.ambientOcclusion.assign(s.triangle.size(), 1.0f);
    for (std::uint32_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0) {
        page.covered[i] = 1;
        texels.push_back({p, i, firstId + i});
      }
    firstId += s.triangle.size();
    result.pages.push_back(std::move(page));
  }
  result.stats.texels = texels.size();
  // A texel's points: its sub-samples when supersampled, else its centre.
  const int pointsPerTexel = options.supersample * options.supersample;
  auto pointsOf = [&](const Texel& t, std::vector<SurfacePoint>& points) {
    const TexelSamples& s = samples[t.page];
    points.clear();
    if (s.subTriangle.empty()) {
      points.push_back({s.position[t.index], s.normal[t.index], s.geometricNormal[t.index],
                        glm::vec2(0.0f), static_cast<std::uint32_t>(s.triangle[t.index])});
      return;
    }
    for (int k = 0; k < pointsPerTexel; ++k) {
      const std::size_t j = static_cast<std::size_t>(t.index) * pointsPerTexel + k;
      // Every sub-sample of a covered texel has a triangle (the centre's own touches the
      // texel); the centre stands in should one not.
      if (s.subTriangle[j] < 0)
        points.push_back({s.position[t.index], s.normal[t.index], s.geometricNormal[t.index],
                          glm::vec2(0.0f), static_cast<std::uint32_t>(s.triangle[t.index])});
      else
        points.push_back({s.subPosition[j], s.subNormal[j], s.subGeometricNormal[j],
                          glm::vec2(0.0f), static_cast<std::uint32_t>(s.subTriangle[j])});
    }
  };
  // Texels in parallel chunks; each texel's value depends on its own random streams alone, so
  // any split gives the same bytes.
  auto forEachTexel = [&](auto work) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, texels.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        setTracingFloatMode();
                        std::uint64_t shadow = 0, path = 0;
                        std::vector<SurfacePoint> points;
                        for (std::size_t k = range.begin(); k != range.end(); ++k) {
                          pointsOf(texels[k], points);
                          work(texels[k], points.data(), static_cast<int>(points.size()), shadow,
                               path);
                        }
                        shadowRays += shadow;
                        pathRays += path;
                      });
  };

  // The exact part and ambient occlusion once, then the sampled part in passes until all
  // samples are in or the time budget is spent (always at least one pass).
  std::vector<glm::vec3> exactPart(texels.size());
  std::vector<PathSums> sampledSum(texels.size());
  forEachTexel([&](const Texel& t, const SurfacePoint* points, int count, std::uint64_t& shadow,
                   std::uint64_t&) {
    const std::size_t k = static_cast<std::size_t>(&t - texels.data());
    exactPart[k] = integrator.exact(points, count, shadow);
    if (options.aoDistance > 0)
      result.pages[t.page].ambientOcclusion[t.index] =
          integrator.ambientOcclusion(points, count, t.id, shadow);
  });
  // Whole rounds of sub-samples per pass, so that a bake stopped by its time budget still
  // weighs every part of each texel the same.
  const int requestedPass =
      std::max(1, options.samplesPerPass > 0 ? options.samplesPerPass : (options.samples + 7) / 8);
  const int passSize = (requestedPass + pointsPerTexel - 1) / pointsPerTexel * pointsPerTexel;
  int done = 0;
  while (done < options.samples) {
    const int first = done, last = std::min(options.samples, done + passSize);
    forEachTexel([&](const Texel& t, const SurfacePoint* points, int count, std::uint64_t& shadow,
                     std::uint64_t& path) {
      const std::size_t k = static_cast<std::size_t>(&t - texels.data());
      integrator.addSamples(points, count, t.id, first, last, sampledSum[k], shadow, path);
    });
    done = last;
    if (options.progress) options.progress(BakeProgress{done, options.samples, elapsed()});
    if (options.timeBudgetSeconds > 0 && elapsed() >= options.timeBudgetSeconds) break;
  }
  for (std::size_t k = 0; k < texels.size(); ++k) {
    LightmapPage& page = result.pages[texels[k].page];
    const PathSums& sums = sampledSum[k];
    const glm::vec3 sampled = (sums.direct + sums.indirect) / static_cast<float>(done);
    page.irradianceOverPi[texels[k].index] = exactPart[k] + sampled;
    page.sampledOverPi[texels[k].index] = sampled;
    page.backfaceFraction[texels[k].index] =
        sums.firstRays > 0 ? static_cast<float>(sums.backfaceHits) / sums.firstRays : 0.0f;
  }
  result.stats.samples = done;
  result.stats.supersample = options.supersample;
  if (options.recordRays) *options.recordRays = tracer.takeRecorded();
  result.stats.integrateSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - integrateStart).count();
  result.stats.shadowRays = shadowRays.load();
  result.stats.pathRays = pathRays.load();
  result.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightbake

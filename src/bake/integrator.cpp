// The bake's integrator: next-event estimation of punctual lights, emissive triangles and a sky
// image, cosine-sampled path tracing, and ambient occlusion, over the wavefront of path_batch.h.
//
// This work follows:
// - Veach and Guibas 1995, "Optimally Combining Sampling Techniques for Monte Carlo Rendering":
//   emitters and the sky image are sampled both by light and by the cosine-distributed bounce,
//   the two combined with the balance heuristic;
// - Pharr, Jakob, Humphreys, "Physically Based Rendering" (4th ed.), 13.1 and 13.4: the path
//   tracer with next-event estimation at every vertex and Russian roulette, whose section
//   comments these are modelled on;
// - the KHR_lights_punctual specification for the lights' falloffs.
#include "bake/integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "bake/sampling.h"
#include "core/math.h"
#include "core/texture.h"

namespace lightbake {

namespace {

// Shadow rays stop this share of their length short of the light they go to (for an emitter,
// at least its origin offset): a light's own geometry, an emissive triangle or a lamp mesh
// drawn round a point light, does not count as in the way.
constexpr float kShadowRayShortening = 1e-4f;

// KHR_lights_punctual's spot falloff divides by cos(inner) - cos(outer); the spec's sample code
// keeps the divisor at least this, so that equal cone angles give a hard edge, not a division
// by zero.
constexpr float kMinimumSpotCosineGap = 0.001f;

// Russian roulette: paths are kept with the probability of their throughput's largest
// component, from this bounce on (the first bounces carry most of the light) ... A kept path's
// throughput is divided by that probability, so its largest component comes back to 1 and the
// next bounce keeps it with its albedo's: path lengths are geometric, 1 / (1 - albedo) bounces
// on average, and where the default (kUnboundedBounces) leaves them to roulette alone only
// kBounceCap stops a path among surfaces of albedo 1.
constexpr int kRouletteFromBounce = 2;
// ... and never with less than this, so that the weight a surviving path gains (1 / this at
// most) keeps the estimate's variance bounded.
constexpr float kRouletteMinimumSurvival = 0.05f;

// Ambient occlusion's random numbers: the texel's seed with this mixed in, and this stream
// number, so that its rays are independent of the paths' (whose seeds are the texel's seed,
// streams the sample numbers).
constexpr std::uint64_t kAmbientOcclusionSeedSalt = 0xA0A0A0A0ull;
constexpr std::uint64_t kAmbientOcclusionStream = 0x5EEDull;
// The shadow mask's rays to lights with a size, likewise: stream kShadowMaskStream + channel.
constexpr std::uint64_t kShadowMaskSeedSalt = 0x5A5A5A5Aull;
constexpr std::uint64_t kShadowMaskStream = 0x3A5Cull;

// Column stages of a batch's vertices (VertexColumns): plain arithmetic on columns, so SIMD
// code. The columns are distinct arrays: without saying so (ivdep), the compiler would need a
// run-time overlap check per pair of them, more than it tries, and leave the loops scalar.

// Row k's square point (squareU, squareV) mapped onto the unit disk: (diskX, diskY), and
// diskRadius2 its squared radius (concentric map).
void concentricDiskPoints(std::size_t n, VertexColumns& c) {
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k)
    concentricDiskPoint(c.squareU[k], c.squareV[k], c.diskX[k], c.diskY[k], c.diskRadius2[k]);
}

// Row k's disk point lifted onto the hemisphere around the vertex's shading normal: the
// bounce direction, usable where it is above the geometric normal.
void liftDiskPoints(std::size_t n, VertexColumns& c) {
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    float u, v, w;
    liftDiskPoint(c.normalX[k], c.normalY[k], c.normalZ[k], c.diskX[k], c.diskY[k],
                  c.diskRadius2[k], u, v, w);
    c.directionX[k] = u, c.directionY[k] = v, c.directionZ[k] = w;
    c.usable[k] = static_cast<float>(
        u * c.geometricNormalX[k] + v * c.geometricNormalY[k] + w * c.geometricNormalZ[k] > 0);
  }
}

// Row k's emitter point (toEmitter from the ray origin): the unit direction, the estimate's
// E/pi per unit radiance (see Integrator::emitted), the shadow ray's length, and usable where
// the point lights the vertex (in front of both, at a distance).
void weighEmitterPoints(std::size_t n, VertexColumns& c) {
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    const float dx = c.toEmitterX[k], dy = c.toEmitterY[k], dz = c.toEmitterZ[k];
    const float distance2 = dx * dx + dy * dy + dz * dz;
    const float distance = std::sqrt(distance2), inverse = 1.0f / distance;
    const float u = dx * inverse, v = dy * inverse, w = dz * inverse;
    const float cosP = c.normalX[k] * u + c.normalY[k] * v + c.normalZ[k] * w;
    const float facing =
        -(c.emitterNormalX[k] * u + c.emitterNormalY[k] * v + c.emitterNormalZ[k] * w);
    const float cosQ = facing + c.emitterTwoSided[k] * (std::abs(facing) - facing);
    const float above =
        c.geometricNormalX[k] * u + c.geometricNormalY[k] * v + c.geometricNormalZ[k] * w;
    // Estimate L cos / (pi pdfLight), weighted by the balance heuristic pdfLight / (pdfLight +
    // pdfCosine): that is L cos / (pi (pdfLight + pdfCosine)) with densities per solid angle,
    // pdfLight = pdfArea d^2 / cosQ; times cosQ above and below, one division.
    const float cosPOverPi = cosP * kInvPiF;
    c.estimatePerRadiance[k] =
        cosPOverPi * cosQ / (c.emitterPdfArea[k] * distance2 + cosPOverPi * cosQ);
    // The shadow ray stops just short of the point, by the same kind of offset as at the
    // origin, so that the emitter itself does not count as in the way.
    c.shadowLength[k] = distance - std::max(c.emitterOffset[k], kShadowRayShortening * distance);
    c.directionX[k] = u, c.directionY[k] = v, c.directionZ[k] = w;
    // & and not &&: no branch, so the loop stays SIMD code.
    c.usable[k] = static_cast<float>((distance2 > 0) & (cosP > 0) & (cosQ > 0) & (above > 0));
  }
}

// Makes `p` the vertex at `position` on triangle t (barycentrics b0, b1, b2): its interpolated
// shading normal, mirrored to the front where it points behind its face (as texel samples are),
// and for the back of a double-sided face (`seesBack`) both normals turned to that side.
inline void hitVertex(SurfacePoint& p, const TriangleRecord& record, std::uint32_t t,
                      const glm::vec3& position, float b0, float b1, float b2, bool seesBack,
                      const RayTracer& tracer) {
  p.triangle = t;
  p.position = position;
  p.geometricNormal = record.faceNormal;
  if (record.flat) {
    p.normal = record.faceNormal;
  } else {
    p.normal = glm::normalize(decodeOctahedral(record.vertexNormals[0]) * b0 +
                              decodeOctahedral(record.vertexNormals[1]) * b1 +
                              decodeOctahedral(record.vertexNormals[2]) * b2);
    if (const float behind = glm::dot(p.normal, p.geometricNormal); behind < 0)
      p.normal -= 2.0f * behind * p.geometricNormal;
  }
  if (seesBack) {
    p.geometricNormal = -p.geometricNormal;
    p.normal = -p.normal;
  }
  p.origin = p.position + tracer.originOffset(p.position) * p.geometricNormal;
}

}  // namespace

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
      const float scale = 1.0f / std::max(kMinimumSpotCosineGap, cosInner - cosOuter);
      const float offset = -cosOuter * scale;
      const float cd = glm::dot(light.direction, -toLight);
      const float angular = std::clamp(cd * scale + offset, 0.0f, 1.0f);
      attenuation *= angular * angular;
    }
    received = light.color * light.intensity * attenuation;  // candela / m^2 = lux
  }
  const float cosine = glm::dot(normal, toLight);
  return cosine > 0 ? received * (cosine * kInvPiF) : glm::vec3(0.0f);
}

Integrator::Integrator(const Scene& scene, const BakeOptions& options, int samples,
                       const RayTracer& tracer)
    : scene_(scene),
      options_(options),
      samples_(samples),
      bounceCap_(bounceCap(options)),
      tracer_(tracer),
      triangles_(triangleRecords(scene)),
      emitters_(scene, tracer, triangles_),
      sky_(options.skyMap ? SkySampler(*options.skyMap) : SkySampler(EnvironmentMap{})) {
  const std::vector<int> masked = shadowMaskChannels(scene, options);
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    Light light = scene.lights[i];
    if (options.lightRadiusOverride >= 0) light.radiusMetres = options.lightRadiusOverride;
    if (options.sunAngleOverrideDegrees >= 0)
      light.angularDiameterRadians = radiansFromDegrees(options.sunAngleOverrideDegrees);
    const bool hasSize = light.type == LightType::Directional ? light.angularDiameterRadians > 0
                                                              : light.radiusMetres > 0;
    (hasSize ? sizedLights_ : exactLights_).push_back(light);
    if (std::find(masked.begin(), masked.end(), static_cast<int>(i)) == masked.end())
      (hasSize ? sizedDirectLights_ : exactDirectLights_).push_back(light);
  }
  // In channel order, with the size overrides as above.
  for (int i : masked) {
    Light light = scene.lights[static_cast<std::size_t>(i)];
    if (options.lightRadiusOverride >= 0) light.radiusMetres = options.lightRadiusOverride;
    if (options.sunAngleOverrideDegrees >= 0)
      light.angularDiameterRadians = radiansFromDegrees(options.sunAngleOverrideDegrees);
    maskChannels_.push_back({light});
  }
}

std::vector<int> shadowMaskChannels(const Scene& scene, const BakeOptions& options,
                                    std::vector<std::string>* warnings) {
  std::vector<int> channels;
  if (!options.shadowmask) return channels;
  std::string extra;
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    if (scene.lights[i].mode != LightMode::Mixed) continue;
    if (channels.size() < static_cast<std::size_t>(kShadowMaskChannels)) {
      channels.push_back(static_cast<int>(i));
      continue;
    }
    extra += (extra.empty() ? "\"" : ", \"") + scene.lights[i].name + "\"";
  }
  if (warnings && !extra.empty())
    warnings->push_back(
        "more than 4 mixed lights: baked as static (their direct light in the "
        "light map, no shadow-mask channel): " +
        extra);
  return channels;
}

glm::vec4 Integrator::shadowMask(const SurfacePoint* points, int count, std::uint64_t texelId,
                                 std::vector<ShadowQuery>& queries,
                                 std::uint64_t& shadowRays) const {
  glm::vec4 mask(1.0f);
  for (std::size_t c = 0; c < maskChannels_.size(); ++c) {
    const std::vector<Light>& one = maskChannels_[c];
    const Light& light = one[0];
    const bool hasSize = light.type == LightType::Directional ? light.angularDiameterRadians > 0
                                                              : light.radiusMetres > 0;
    Random rng(mix64(options_.seed ^ mix64(texelId) ^ kShadowMaskSeedSalt), kShadowMaskStream + c);
    const int rays = hasSize ? samples_ : count;
    // The unshadowed irradiance of every ray's point (what the light map's estimate would
    // have at full visibility, rays below the surface included), and the shadow rays.
    double unshadowed = 0.0, arrived = 0.0;
    queries.clear();
    for (int s = 0; s < rays; ++s) {
      const SurfacePoint& p = points[s % count];
      glm::vec3 toLight;
      float distance;
      const glm::vec3 e = punctualIrradianceOverPi(light, p.position, p.normal, toLight, distance);
      if (e == glm::vec3(0.0f) || glm::dot(p.geometricNormal, toLight) <= 0) continue;
      unshadowed += luminance(e);
      punctual(p, one, hasSize ? &rng : nullptr, glm::vec3(1.0f), static_cast<std::uint32_t>(s),
               true, queries);
    }
    for (const ShadowQuery& q : queries)
      if (!tracer_.occluded(q.ray.origin, q.ray.direction, 0.0f, q.ray.tFar))
        arrived += luminance(q.value);
    shadowRays += queries.size();
    if (unshadowed > 0.0)
      mask[static_cast<int>(c)] = static_cast<float>(std::min(1.0, arrived / unshadowed));
  }
  return mask;
}

glm::vec3 Integrator::exact(const SurfacePoint* points, int count,
                            std::vector<ShadowQuery>& queries, std::uint64_t& shadowRays,
                            glm::vec4* moments) const {
  queries.clear();
  // Each query's path is the point it leaves from.
  for (int k = 0; k < count; ++k)
    punctual(points[k], exactDirectLights_, nullptr, glm::vec3(1.0f), static_cast<std::uint32_t>(k),
             true, queries);
  glm::vec3 sum(0.0f);
  glm::vec4 moment(0.0f);
  for (const ShadowQuery& q : queries)
    if (!tracer_.occluded(q.ray.origin, q.ray.direction, 0.0f, q.ray.tFar)) {
      sum += q.value;
      if (moments) addMoments(moment, luminance(q.value), q.ray.direction, points[q.path].normal);
    }
  shadowRays += queries.size();
  if (moments) *moments = count == 1 ? moment : moment / static_cast<float>(count);
  return count == 1 ? sum : sum / static_cast<float>(count);
}

void Integrator::trace(PathBatch& b, std::uint64_t& shadowRays, std::uint64_t& pathRays) const {
  b.vertices.resize(b.paths.size());
  std::iota(b.vertices.begin(), b.vertices.end(), 0u);
  const bool directional = options_.directional;
  while (!b.vertices.empty()) {
    // Shade every waiting vertex: its shadow rays and its next ray
    b.shadows.clear();
    b.bounces.clear();
    atVertices(b);
    // Trace the shadow rays; add the light of those that arrive
    if (!b.shadows.empty())
      tracer_.occluded(&b.shadows[0].ray, b.shadows.size(), sizeof(ShadowQuery));
    for (std::size_t k = 0; k < b.shadows.size(); ++k) {
      const ShadowQuery& q = b.shadows[k];
      if (q.ray.blocked()) continue;
      PathState& s = b.paths[q.path];
      (q.direct ? s.sums.direct : s.sums.indirect) += q.value;
      // A direct query leaves from the texel's own point, the path's vertex still.
      if (directional && q.direct)
        addMoments(s.moments, luminance(q.value), q.ray.direction, s.vertex.normal);
    }
    shadowRays += b.shadows.size();
    // Trace the bounce rays; shade their hits into the next vertices
    if (!b.bounces.empty())
      tracer_.intersect(&b.bounces[0].ray, b.bounces.size(), sizeof(BounceQuery));
    pathRays += b.bounces.size();
    b.nextVertices.clear();
    for (std::size_t k = 0; k < b.bounces.size(); ++k) {
      const std::uint32_t i = b.bounces[k].path;
      if (shadeHit(b.paths[i], b.bounces[k].ray)) b.nextVertices.push_back(i);
    }
    std::swap(b.vertices, b.nextVertices);
  }
}

float Integrator::ambientOcclusion(const SurfacePoint* points, int count, std::uint64_t texelId,
                                   std::uint64_t& shadowRays) const {
  Random rng(mix64(options_.seed ^ mix64(texelId) ^ kAmbientOcclusionSeedSalt),
             kAmbientOcclusionStream);
  int open = 0, cast = 0;
  for (int s = 0; s < samples_; ++s) {
    const SurfacePoint& p = points[s % count];
    const glm::vec3 w = cosineDirection(p.normal, rng);
    if (glm::dot(w, p.geometricNormal) <= 0) continue;  // below the surface: not a direction
    ++cast;
    ++shadowRays;
    if (!tracer_.occluded(p.origin, w, 0.0f, options_.aoDistance)) ++open;
  }
  return cast > 0 ? static_cast<float>(open) / static_cast<float>(cast) : 1.0f;
}

bool Integrator::freeRayHit(const RayTracer::RayHit& hit, SurfacePoint& p, glm::vec3& emitted,
                            glm::vec3& albedoOut, bool& back, bool& bounces) const {
  const glm::vec3& w = hit.ray.direction;
  back = false;
  bounces = true;
  albedoOut = glm::vec3(0.0f);
  if (hit.triangle < 0) {
    emitted = skyRadiance(w);
    return false;
  }
  const auto t = static_cast<std::uint32_t>(hit.triangle);
  const TriangleRecord& record = triangles_[t];
  const bool seesBack = glm::dot(record.faceNormal, w) > 0;
  emitted = glm::vec3(0.0f);
  if (seesBack && !record.doubleSided) {
    back = true;
    return false;
  }
  const float b1 = hit.u, b2 = hit.v, b0 = 1.0f - b1 - b2;
  if (record.emitterPdfArea > 0 || record.emissionTextured) emitted = emission(t, b1, b2);
  albedoOut = albedo(t, b1, b2);
  bounces = record.bounces;
  // The hit as a path's vertex, as shadeHit makes it.
  hitVertex(p, record, t, hit.ray.origin + hit.ray.tFar * w, b0, b1, b2, seesBack, tracer_);
  return true;
}

void Integrator::lightsSeenFrom(const glm::vec3& position, float originOffset,
                                std::vector<std::pair<glm::vec3, glm::vec3>>& out,
                                std::uint64_t& shadowRays) const {
  out.clear();
  for (const std::vector<Light>* lights : {&exactLights_, &sizedLights_})
    for (const Light& light : *lights) {
      glm::vec3 toLight(0.0f, 0.0f, 1.0f), facing(0.0f, 0.0f, 1.0f);
      float distance = 0.0f;
      // The normal-incidence irradiance: first the direction, then E/pi facing it.
      punctualIrradianceOverPi(light, position, facing, toLight, distance);
      facing = toLight;
      const glm::vec3 e = punctualIrradianceOverPi(light, position, facing, toLight, distance);
      if (e == glm::vec3(0.0f)) continue;
      const float tFar = std::isinf(distance) ? std::numeric_limits<float>::infinity()
                                              : distance * (1.0f - kShadowRayShortening);
      ++shadowRays;
      if (tracer_.occluded(position, toLight, originOffset, tFar)) continue;
      out.emplace_back(toLight, e * kPiF);
    }
}

// The paths at a vertex (b.vertices): their next-event estimates (shadow rays) and their next
// rays. Lights without a size at the texel's own point are the exact part, done apart. Each
// path draws its random numbers in the same order whatever the batch: sized lights, emitter,
// bounce, sky.
inline void Integrator::atVertices(PathBatch& b) const {
  // Sample punctual lights: exact ones past the texel's own point, sized ones everywhere
  if (!exactLights_.empty() || !sizedLights_.empty())
    for (std::uint32_t i : b.vertices) {
      PathState& s = b.paths[i];
      const bool direct = s.depth == 0;
      if (!direct && !exactLights_.empty())
        punctual(s.vertex, exactLights_, nullptr, s.throughput, i, false, b.shadows);
      // Mixed lights in a shadow-mask channel give no direct light, only bounced light.
      const std::vector<Light>& sized = direct ? sizedDirectLights_ : sizedLights_;
      if (!sized.empty()) punctual(s.vertex, sized, &s.rng, s.throughput, i, direct, b.shadows);
    }
  // Gather the vertices into columns and draw their random numbers: an emitter, a point of it,
  // the bounce's square point
  VertexColumns& c = b.columns;
  const std::size_t n = b.vertices.size();
  c.reserveRows(n);
  const bool emitters = !emitters_.empty();
  for (std::size_t k = 0; k < n; ++k) {
    PathState& s = b.paths[b.vertices[k]];
    const SurfacePoint& p = s.vertex;
    c.normalX[k] = p.normal.x, c.normalY[k] = p.normal.y, c.normalZ[k] = p.normal.z;
    c.geometricNormalX[k] = p.geometricNormal.x, c.geometricNormalY[k] = p.geometricNormal.y,
    c.geometricNormalZ[k] = p.geometricNormal.z;
    c.originX[k] = p.origin.x, c.originY[k] = p.origin.y, c.originZ[k] = p.origin.z;
    if (emitters) {
      const std::uint32_t e = emitters_.pick(s.rng.uniform());
      // An emitter does not light itself.
      c.emitter[k] = emitters_[e].triangle == p.triangle ? VertexColumns::kNoEmitter : e;
      const glm::vec2 u = s.rng.uniform2();
      c.emitterB1[k] = u.x, c.emitterB2[k] = u.y;
    }
    const glm::vec2 u = s.rng.uniform2();
    c.squareU[k] = u.x, c.squareV[k] = u.y;
  }
  // Sample emitters, then the sky image, then the bounce
  if (emitters) emitted(b);
  if (!sky_.empty())
    for (std::uint32_t i : b.vertices) skyLight(b.paths[i], i, b.paths[i].depth == 0, b.shadows);
  bounceDirections(b);
}

// Cosine-distributed next rays (Malley's method: a uniform point of the unit disk, from the
// concentric map, lifted onto the hemisphere). Cosine sampling makes the estimator of E/pi the
// incoming radiance itself.
inline void Integrator::bounceDirections(PathBatch& b) const {
  VertexColumns& c = b.columns;
  const std::size_t n = b.vertices.size();
  concentricDiskPoints(n, c);
  liftDiskPoints(n, c);
  for (std::size_t k = 0; k < n; ++k)
    if (c.usable[k] != 0.0f) {  // else below the surface: no light
      BounceQuery& q = b.bounces.emplace_back();
      q.ray.set(glm::vec3(c.originX[k], c.originY[k], c.originZ[k]),
                std::numeric_limits<float>::infinity(),
                glm::vec3(c.directionX[k], c.directionY[k], c.directionZ[k]));
      q.path = b.vertices[k];
    }
}

// Punctual lights at p, one shadow ray each, their light times `scale`. Without `rng` (lights
// without a size) the ray is exact; with it, it goes to a random point of the light, so that
// averaging over samples gives the soft shadow.
inline void Integrator::punctual(const SurfacePoint& p, const std::vector<Light>& lights,
                                 Random* rng, const glm::vec3& scale, std::uint32_t path,
                                 bool direct, std::vector<ShadowQuery>& out) const {
  for (const Light& light : lights) {
    glm::vec3 toLight;
    float distance;
    const glm::vec3 e = punctualIrradianceOverPi(light, p.position, p.normal, toLight, distance);
    if (e == glm::vec3(0.0f) || glm::dot(p.geometricNormal, toLight) <= 0) continue;
    glm::vec3 direction = toLight;
    float tFar = std::isinf(distance) ? std::numeric_limits<float>::infinity()
                                      : distance * (1.0f - kShadowRayShortening);
    if (rng) {
      // A point of a disk facing p: of the light's radius at its distance, or of the sun's
      // angular radius at unit distance.
      const glm::vec2 disk = uniformDiskPolar(rng->uniform2());
      const glm::vec3 t = glm::normalize(orthogonal(toLight)), b = glm::cross(toLight, t);
      const glm::vec3 onDisk = t * disk.x + b * disk.y;
      if (light.type == LightType::Directional) {
        direction =
            glm::normalize(toLight + onDisk * std::tan(0.5f * light.angularDiameterRadians));
      } else {
        const glm::vec3 target = light.position + onDisk * light.radiusMetres;
        const glm::vec3 d = target - p.origin;
        const float length = glm::length(d);
        direction = d / length;
        tFar = length * (1.0f - kShadowRayShortening);
      }
      if (glm::dot(direction, p.geometricNormal) <= 0) continue;
    }
    pushShadowQuery(out, p.origin, tFar, direction, path, scale * e, direct);
  }
}

inline glm::vec2 Integrator::texcoord0(std::uint32_t t, float b1, float b2) const {
  const glm::uvec3 v = scene_.triangles[t];
  return scene_.texcoords0[v.x] * (1.0f - b1 - b2) + scene_.texcoords0[v.y] * b1 +
         scene_.texcoords0[v.z] * b2;
}

// Emitted radiance of triangle t at barycentric (b1, b2).
inline glm::vec3 Integrator::emission(std::uint32_t t, float b1, float b2) const {
  const TriangleRecord& r = triangles_[t];
  if (!r.emissionTextured) return r.emission;
  const Material& m = scene_.materials[scene_.triangleMaterial[t]];
  return r.emission * glm::vec3(sampleSrgbTexture(
                          scene_.images[static_cast<std::size_t>(m.emissiveTexture.image)],
                          m.emissiveTexture, texcoord0(t, b1, b2)));
}

inline glm::vec3 Integrator::albedo(std::uint32_t t, float b1, float b2) const {
  const TriangleRecord& r = triangles_[t];
  if (!r.albedoTextured) return r.albedo;
  const Material& m = scene_.materials[scene_.triangleMaterial[t]];
  const glm::vec3 c =
      glm::vec3(m.baseColorFactor) *
      glm::vec3(sampleSrgbTexture(scene_.images[static_cast<std::size_t>(m.baseColorTexture.image)],
                                  m.baseColorTexture, texcoord0(t, b1, b2)));
  return glm::clamp(c, glm::vec3(0.0f), glm::vec3(1.0f));
}

// One next-event estimate of E/pi from emissive triangles per path at a vertex, weighted by
// multiple importance sampling (balance heuristic) against the cosine-sampled ray that could
// hit the same point.
inline void Integrator::emitted(PathBatch& b) const {
  VertexColumns& c = b.columns;
  const std::size_t n = b.vertices.size();
  // Place each vertex's point on its emitter
  for (std::size_t k = 0; k < n; ++k) {
    // The emitter and the square point that atVertices drew; a self-lit vertex still gets a
    // point of its emitter, to keep the loop free of branches (its light is dropped below).
    const Emitter& e = emitters_[c.emitter[k] == VertexColumns::kNoEmitter ? 0 : c.emitter[k]];
    float b1 = c.emitterB1[k], b2 = c.emitterB2[k];
    foldIntoTriangle(b1, b2);
    const glm::vec3 q = e.corner + b1 * e.edge1 + b2 * e.edge2;
    // Directions and distances from the lifted origin, which the shadow ray leaves from (it
    // is a hair from the surface point: the difference is far under the sampling noise).
    c.emitterB1[k] = b1, c.emitterB2[k] = b2;
    c.toEmitterX[k] = q.x - c.originX[k], c.toEmitterY[k] = q.y - c.originY[k],
    c.toEmitterZ[k] = q.z - c.originZ[k];
    c.emitterNormalX[k] = e.normal.x, c.emitterNormalY[k] = e.normal.y,
    c.emitterNormalZ[k] = e.normal.z;
    c.emitterPdfArea[k] = e.pdfArea;
    c.emitterTwoSided[k] = e.doubleSided ? 1.0f : 0.0f;
    c.emitterOffset[k] = e.offset;
  }
  // Weigh the points: direction, MIS-weighted estimate, shadow ray length
  weighEmitterPoints(n, c);
  // Queue a shadow ray for each usable point (or add its light where the ray has no length)
  for (std::size_t k = 0; k < n; ++k) {
    if (c.emitter[k] == VertexColumns::kNoEmitter || c.usable[k] == 0.0f) continue;
    const Emitter* e = &emitters_[c.emitter[k]];
    const std::uint32_t path = b.vertices[k];
    PathState& s = b.paths[path];
    const bool direct = s.depth == 0;
    const glm::vec3 value =
        s.throughput *
        (e->textured ? emission(e->triangle, c.emitterB1[k], c.emitterB2[k]) : e->emission) *
        c.estimatePerRadiance[k];
    if (c.shadowLength[k] > 0)
      pushShadowQuery(
          b.shadows, glm::vec3(c.originX[k], c.originY[k], c.originZ[k]), c.shadowLength[k],
          glm::vec3(c.directionX[k], c.directionY[k], c.directionZ[k]), path, value, direct);
    else
      (direct ? s.sums.direct : s.sums.indirect) += value;
  }
}

inline glm::vec3 Integrator::skyRadiance(const glm::vec3& w) const {
  return options_.skyMap ? options_.skyMapScale * options_.skyMap->lookup(w) : options_.skyRadiance;
}

// One next-event estimate of E/pi from a sky image, its directions drawn in proportion to its
// radiance, weighted by the balance heuristic against the cosine-sampled ray. A constant sky
// needs none: cosine sampling is already exact for it but for visibility.
inline void Integrator::skyLight(PathState& s, std::uint32_t path, bool direct,
                                 std::vector<ShadowQuery>& out) const {
  const SurfacePoint& p = s.vertex;
  float pdfSky = 0.0f;
  const glm::vec2 u = s.rng.uniform2();
  const glm::vec3 w = sky_.sample(u.x, u.y, pdfSky);
  const float cosP = glm::dot(p.normal, w);
  if (!(pdfSky > 0) || cosP <= 0 || glm::dot(p.geometricNormal, w) <= 0) return;
  // (L cos / pi) / pdfSky x pdfSky / (pdfSky + pdfCosine), with pdfCosine = cos / pi
  pushShadowQuery(
      out, p.origin, std::numeric_limits<float>::infinity(), w, path,
      s.throughput * skyRadiance(w) * balanceHeuristic(cosineHemispherePdf(cosP), pdfSky), direct);
}

// What the path's ray along w found: light from the sky or an emitter, and the next vertex.
// False when the path ends here.
inline bool Integrator::shadeHit(PathState& s, const RayTracer::RayHit& hit) const {
  const glm::vec3& w = hit.ray.direction;
  const int bounce = s.depth++;
  glm::vec3& sum = bounce == 0 ? s.sums.direct : s.sums.indirect;
  SurfacePoint& p = s.vertex;
  // With directional light maps, light found along the first ray arrives along w.
  const bool moments = bounce == 0 && options_.directional;
  if (bounce == 0) {
    ++s.sums.firstRays;
    if (options_.directional) s.firstDirection = w, s.firstCosine = glm::dot(p.normal, w);
  }
  // Add the sky's light for a ray that escaped, and end the path
  if (hit.triangle < 0) {
    // With a sky image, weighted against its next-event estimate (balance heuristic).
    float weight = 1.0f;
    if (!sky_.empty())
      weight = balanceHeuristic(cosineHemispherePdf(glm::dot(p.normal, w)), sky_.pdf(w));
    const glm::vec3 light = s.throughput * skyRadiance(w) * weight;
    sum += light;
    if (moments) addMoments(s.moments, luminance(light), w, p.normal);
    return false;
  }
  const auto t = static_cast<std::uint32_t>(hit.triangle);
  const TriangleRecord& record = triangles_[t];
  const bool seesBack = glm::dot(record.faceNormal, w) > 0;
  // Texel validity: a sample point inside geometry sees the back of single-sided faces.
  if (bounce == 0 && seesBack && !record.doubleSided) ++s.sums.backfaceHits;
  const float b1 = hit.u, b2 = hit.v, b0 = 1.0f - b1 - b2;
  // Add an emitter's light at the hit, weighted against next-event estimation
  // The cosine-sampled ray's share, by the balance heuristic against next-event estimation's
  // chance of sampling the same point. This is direct light at p, so it counts whatever the
  // bounce limit.
  if (record.emitterPdfArea > 0) {
    const float cosQ =
        record.doubleSided || !seesBack ? std::abs(glm::dot(record.faceNormal, w)) : 0.0f;
    if (cosQ > 0) {
      const float pdfLight = record.emitterPdfArea * hit.ray.tFar * hit.ray.tFar / cosQ;
      const float pdfCosine = cosineHemispherePdf(glm::dot(p.normal, w));
      const glm::vec3 light =
          s.throughput * emission(t, b1, b2) * balanceHeuristic(pdfCosine, pdfLight);
      sum += light;
      if (moments) addMoments(s.moments, luminance(light), w, p.normal);
    }
  }
  // End the path at the bounce limit (or cap) or at the back of a single-sided face (black)
  if (bounce >= bounceCap_) return false;
  if (!record.bounces) return false;  // contributeGI off
  if (seesBack && !record.doubleSided) return false;
  s.throughput *= albedo(t, b1, b2);
  // Possibly end the path by Russian roulette, which keeps long paths cheap and unbiased
  if (bounce >= kRouletteFromBounce) {
    const float keep = std::clamp(std::max({s.throughput.r, s.throughput.g, s.throughput.b}),
                                  kRouletteMinimumSurvival, 1.0f);
    if (s.rng.uniform() >= keep) return false;
    s.throughput /= keep;
  }
  // Make the hit the path's next vertex
  // Its light towards us is albedo x (E/pi there). The hit point comes from the ray, not the
  // vertices (no memory to wait for); its error, the distance's rounding, is far under the
  // origin offset.
  hitVertex(p, record, t, p.origin + hit.ray.tFar * w, b0, b1, b2, seesBack, tracer_);
  return true;
}

}  // namespace lightbake

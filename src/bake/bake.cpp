// Light transport: punctual lights (one shadow ray each), emissive triangles by next-event
// estimation, a constant sky, and indirect light by path tracing with cosine-sampled bounces.
#include <lightbake/bake.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <lightbake/error.h>

#include "bake/texel_links.h"
#include "bake/unocclude.h"
#include "core/huge_pages.h"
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

// Unit vectors in 32 bits: octahedral mapping (Cigolle et al. 2014, "A Survey of Efficient
// Representations for Independent Unit Vectors"), 16-bit signed components, error under 1e-4 rad.
std::array<std::int16_t, 2> octahedral(const glm::vec3& n) {
  glm::vec2 p = glm::vec2(n) / (std::abs(n.x) + std::abs(n.y) + std::abs(n.z));
  if (n.z < 0)
    p = (1.0f - glm::abs(glm::vec2(p.y, p.x))) *
        glm::vec2(p.x >= 0 ? 1.0f : -1.0f, p.y >= 0 ? 1.0f : -1.0f);
  return {static_cast<std::int16_t>(std::lround(std::clamp(p.x, -1.0f, 1.0f) * 32767.0f)),
          static_cast<std::int16_t>(std::lround(std::clamp(p.y, -1.0f, 1.0f) * 32767.0f))};
}

glm::vec3 fromOctahedral(const std::int16_t* e) {
  const float x = static_cast<float>(e[0]) * (1.0f / 32767.0f);
  const float y = static_cast<float>(e[1]) * (1.0f / 32767.0f);
  glm::vec3 n(x, y, 1.0f - std::abs(x) - std::abs(y));
  const float t = std::max(-n.z, 0.0f);
  n.x += n.x >= 0 ? -t : t;
  n.y += n.y >= 0 ? -t : t;
  return n;  // not unit: the caller normalizes what it interpolates
}

// What a path needs of a triangle it hits, in one cache line: a hit then misses the cache once,
// where the material (a large struct), the index buffer and three vertices' normals cost several
// dependent misses on a large scene.
struct alignas(64) TriangleRecord {
  glm::vec3 faceNormal{0.0f, 0.0f, 1.0f};  // unit geometric normal
  // Density per unit area of next-event estimation picking a point here; 0: emits nothing.
  float emitterPdfArea = 0.0f;
  glm::vec3 albedo{1.0f};                 // baseColorFactor, clamped; unused when albedoTextured
  glm::vec3 emission{0.0f};               // emissiveFactor x strength; unused when emissionTextured
  std::int16_t vertexNormals[3][2] = {};  // octahedral; unused when flat
  bool doubleSided = false, albedoTextured = false, emissionTextured = false;
  bool flat = true;  // the vertex normals are the face normal
};

// An emissive triangle as next-event estimation samples it.
struct Emitter {
  glm::vec3 corner, edge1, edge2;  // a point of it is corner + a edge1 + b edge2
  glm::vec3 normal;
  // Density per unit area of picking a point of it: its share of the power over its area.
  float pdfArea = 0.0f;
  glm::vec3 emission;  // emissiveFactor x strength; times the texture where textured
  // The origin offset (RayTracer::originOffset) of its farthest-out corner, at least that of
  // any of its points: shadow rays stop this short of it.
  float offset = 0.0f;
  std::uint32_t triangle = 0;
  bool doubleSided = false, textured = false;
};

// Emissive triangles, picked in proportion to their power with Vose's alias method.
class Emitters {
 public:
  Emitters(const Scene& scene, const RayTracer& tracer, std::vector<TriangleRecord>& records) {
    std::vector<double> power, areas;
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
      if (scene.triangleDegenerate[t]) continue;
      const Material& m = scene.materials[scene.triangleMaterial[t]];
      const glm::vec3 e = m.emission();
      const double luminance = 0.2126 * e.r + 0.7152 * e.g + 0.0722 * e.b;
      if (!(luminance > 0)) continue;
      const glm::uvec3 v = scene.triangles[t];
      Emitter emitter;
      emitter.corner = scene.positions[v.x];
      emitter.edge1 = scene.positions[v.y] - scene.positions[v.x];
      emitter.edge2 = scene.positions[v.z] - scene.positions[v.x];
      emitter.normal = records[t].faceNormal;
      emitter.emission = e;
      for (int c = 0; c < 3; ++c)
        emitter.offset = std::max(emitter.offset, tracer.originOffset(scene.positions[v[c]]));
      emitter.triangle = static_cast<std::uint32_t>(t);
      emitter.doubleSided = m.doubleSided;
      emitter.textured = m.emissiveTexture.image >= 0;
      const double area =
          0.5 * glm::length(glm::cross(glm::dvec3(emitter.edge1), glm::dvec3(emitter.edge2)));
      areas.push_back(area);
      emitters_.push_back(emitter);
      power.push_back(luminance * area * (m.doubleSided ? 2.0 : 1.0));
    }
    const std::size_t n = power.size();
    alias_.resize(n);
    threshold_.resize(n);
    double total = 0.0;
    for (double p : power) total += p;
    std::vector<double> scaled(n);
    std::vector<std::size_t> small, large;
    for (std::size_t i = 0; i < n; ++i) {
      emitters_[i].pdfArea = static_cast<float>(power[i] / total) / static_cast<float>(areas[i]);
      records[emitters_[i].triangle].emitterPdfArea = emitters_[i].pdfArea;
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

  bool empty() const { return emitters_.empty(); }

  // An emitter, drawn in proportion to its power from one uniform u: its integer
  // part (scaled by the count) picks a column of the table, the fraction its threshold.
  std::uint32_t pick(float u) const {
    const float scaled = u * static_cast<float>(emitters_.size());
    const std::size_t i = std::min(emitters_.size() - 1, static_cast<std::size_t>(scaled));
    const float fraction = scaled - static_cast<float>(i);
    return fraction < threshold_[i] ? static_cast<std::uint32_t>(i) : alias_[i];
  }
  const Emitter& operator[](std::uint32_t i) const { return emitters_[i]; }

 private:
  std::vector<Emitter> emitters_;
  std::vector<float> threshold_;
  std::vector<std::uint32_t> alias_;
};

struct SurfacePoint {
  glm::vec3 position, normal, geometricNormal;  // normals unit, on the side light arrives from
  glm::vec3 origin;  // where rays leave from: position lifted off the surface along geometricNormal
  std::uint32_t triangle;
};

// Fills `p` in place (see push() below on why not by value).
void setSurfacePoint(SurfacePoint& p, const RayTracer& tracer, const glm::vec3& position,
                     const glm::vec3& normal, const glm::vec3& geometricNormal,
                     std::uint32_t triangle) {
  p.position = position;
  p.normal = normal;
  p.geometricNormal = geometricNormal;
  p.origin = position + tracer.originOffset(position) * geometricNormal;
  p.triangle = triangle;
}

glm::vec3 orthogonal(const glm::vec3& n) {
  return std::abs(n.x) > 0.5f ? glm::vec3(-n.y, n.x, 0.0f) : glm::vec3(0.0f, -n.z, n.y);
}

// Cosine-distributed direction around unit `n` (Malley's method: a uniform point of the unit disk
// lifted onto the hemisphere), in the branchless orthonormal basis of Duff et al. 2017
// ("Building an Orthonormal Basis, Revisited"), which needs no normalization. The disk point is
// drawn by rejection from the square (1.27 tries on average): cheaper than a sine and a cosine.
inline glm::vec3 cosineDirection(const glm::vec3& n, Random& rng) {
  float x, y, r2;
  do {
    const glm::vec2 u = rng.uniform2();
    x = 2.0f * u.x - 1.0f;
    y = 2.0f * u.y - 1.0f;
    r2 = x * x + y * y;
  } while (r2 >= 1.0f);
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z), b = n.x * n.y * a;
  const glm::vec3 t(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
  const glm::vec3 s(b, sign + n.y * n.y * a, -n.y);
  return t * x + s * y + n * std::sqrt(1.0f - r2);
}

// What a texel's paths add up to.
struct PathSums {
  glm::vec3 direct{0.0f};    // light arriving straight from a light, an emitter or the sky
  glm::vec3 indirect{0.0f};  // light that bounced at least once on the way
  std::uint32_t backfaceHits = 0, firstRays = 0;  // first-vertex rays, and those seeing a back face
};

// One path of a batch, between two of its rays.
struct PathState {
  PathState(std::uint64_t seed, std::uint64_t stream) : rng(seed, stream) {}
  SurfacePoint vertex;
  Random rng;
  glm::vec3 throughput{1.0f};
  PathSums sums;  // this path's own
  int depth = 0;  // rays traced from its vertices so far: 0 at the texel
};

// A shadow ray and the light it brings to its path's sums when nothing is in the way.
struct ShadowQuery {
  // Left uninitialized, as push() writes every field: emplace_back() would zero them first.
  ShadowQuery() {}
  RayTracer::Ray ray;  // first, so that the queries go to RayTracer::occluded as they are
  std::uint32_t path;
  glm::vec3 value;
  bool direct;
};

// Queries are written field by field into their slot: built apart and copied in, they made the
// processor reload wide words of just-written narrow stores (a store-forwarding stall) per ray.
void push(std::vector<ShadowQuery>& out, const glm::vec3& origin, float tFar,
          const glm::vec3& direction, std::uint32_t path, const glm::vec3& value, bool direct) {
  ShadowQuery& q = out.emplace_back();
  q.ray.set(origin, tFar, direction);
  q.path = path;
  q.value = value;
  q.direct = direct;
}

// A path's next ray, and then its hit. It carries its origin, so that the tracing loop reads its
// rays in order rather than gathering origins from the paths.
struct BounceQuery {
  BounceQuery() {}        // uninitialized, as ShadowQuery: RayHit::set and Embree write it
  RayTracer::RayHit ray;  // first, so that the queries go to RayTracer::intersect as they are
  std::uint32_t path;
};

// Paths traced together, a bounce at a time (a wavefront): every path's shading is done, then all
// their rays are traced, then all hits are shaded. Shading independent paths back to back lets
// the processor overlap their latencies (square roots, divisions, cache misses), where one path
// at a time waits on each; the tracing loops are then as tight as a bare Embree loop. Each path's
// sums depend on its own stream alone, so a batch of any make-up gives the same bytes.
// The vertices of a batch in columns (structure of arrays), for the stages of `atVertices`
// that are plain arithmetic over all of them: written so, each stage is a short loop of
// independent iterations that the compiler turns into SIMD code and the core overlaps,
// where one long loop body per vertex kept one vertex in flight at a time.
struct VertexColumns {
  float *dx, *dy, *dz;  // to the emitter point, or the disk point (x, y, r^2)
  float *nx, *ny, *nz, *gx, *gy, *gz, *ox, *oy, *oz;  // normals, ray origin
  float *su, *sv;                                     // the disk point's square point
  float *ex, *ey, *ez, *pdfArea, *twoSided, *offset;  // the emitter's
  float *wx, *wy, *wz, *factor, *tFar, *ok;           // results
  float *ba, *bb;          // the emitter point's barycentrics (of corners 1 and 2)
  std::uint32_t* emitter;  // the emitter picked, or kNone for one that would light itself
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;
  static constexpr std::size_t kColumns = 29;

  // At least n rows. Columns never shrink: grown again from a shorter size, they would be
  // zeroed, work for nothing that every bounce's fewer paths would repeat.
  // The columns share one block, each starting 144 bytes further on modulo 4 KiB than the one
  // before: columns of a power-of-two size, as separate allocations, sit a multiple of 4 KiB
  // apart, and then a store to row k of one and a load from row k of another look alike to the
  // core's memory disambiguation (which compares the low 12 address bits): the load waits for
  // the store ("4K aliasing"). That made the bake's speed depend on where the allocator put
  // them, run to run, by up to 20%.
  void reserveRows(std::size_t n) {
    if (rows_ >= n) return;
    const std::size_t pitch = (n * sizeof(float) + 4095) / 4096 * 4096 + 144;  // bytes
    storage_.assign(kColumns * pitch + 64, 0);
    char* base = storage_.data();
    base += (64 - reinterpret_cast<std::uintptr_t>(base) % 64) % 64;  // cache-line aligned
    float** columns[kColumns - 1] = {
        &dx, &dy, &dz, &nx,      &ny,       &nz,     &gx, &gy, &gz, &ox,     &oy,   &oz, &su, &sv,
        &ex, &ey, &ez, &pdfArea, &twoSided, &offset, &wx, &wy, &wz, &factor, &tFar, &ok, &ba, &bb};
    for (std::size_t j = 0; j + 1 < kColumns; ++j)
      *columns[j] = reinterpret_cast<float*>(base + j * pitch);
    emitter = reinterpret_cast<std::uint32_t*>(base + (kColumns - 1) * pitch);
    rows_ = n;
  }

 private:
  std::vector<char> storage_;
  std::size_t rows_ = 0;
};

// Column k's point (su, sv) of the unit square mapped onto the unit disk: (dx, dy), and
// dz = its squared radius. Shirley and Chiu's concentric map, which keeps areas (so a uniform
// point of the square gives a uniform point of the disk) and needs one draw where rejection
// from the square takes 1.27 and a branch the processor cannot predict. Its angle's sine and
// cosine are polynomials (Taylor to within 3e-7 on [-pi/4, pi/4]) and its cases selects, so
// the loop is SIMD code.
void concentricDiskPoints(std::size_t n, VertexColumns& c) {
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    const float a = 2.0f * c.su[k] - 1.0f, b = 2.0f * c.sv[k] - 1.0f;
    // The larger of |a|, |b| is the radius; the other over it, times pi/4, the angle from the
    // nearer axis.
    // Selects as arithmetic on 0 or 1: GCC's vectorizer takes these, not ?: on floats.
    const float wide = static_cast<float>(std::abs(a) > std::abs(b));
    const float r = b + wide * (a - b), other = a + wide * (b - a);
    // |other| <= |r|, so at r = 0 it is 0 too, and so is t.
    const float t = other / (r + static_cast<float>(r == 0.0f));
    const float theta = 0.78539816339744831f * t, theta2 = theta * theta;
    const float sine =
        theta * (1.0f + theta2 * (-1.0f / 6 + theta2 * (1.0f / 120 + theta2 * (-1.0f / 5040))));
    const float cosine =
        1.0f +
        theta2 * (-0.5f + theta2 * (1.0f / 24 + theta2 * (-1.0f / 720 + theta2 * (1.0f / 40320))));
    c.dx[k] = r * (sine + wide * (cosine - sine));
    c.dy[k] = r * (cosine + wide * (sine - cosine));
    c.dz[k] = r * r;
  }
}

// Column k's disk point (dx, dy; dz = its squared radius) lifted onto the hemisphere around the
// normal (nx, ny, nz), in the basis of Duff et al.: (wx, wy, wz), and ok = 1 where that is
// above the geometric normal (gx, gy, gz). Plain arithmetic on columns, so SIMD code.
void liftDiskPoints(std::size_t n, VertexColumns& c) {
  // The columns are distinct arrays: without saying so, the compiler would need a run-time
  // overlap check per pair of them, more than it tries, and leave the loop scalar.
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    const float sign = std::copysign(1.0f, c.nz[k]);
    const float a = -1.0f / (sign + c.nz[k]), b = c.nx[k] * c.ny[k] * a;
    const float up = std::sqrt(std::max(0.0f, 1.0f - c.dz[k]));
    // t = (1 + sign nx^2 a, sign b, -sign nx), s = (b, sign + ny^2 a, -ny); w = t x + s y + n up
    const float u = (1.0f + sign * c.nx[k] * c.nx[k] * a) * c.dx[k] + b * c.dy[k] + c.nx[k] * up;
    const float v = sign * b * c.dx[k] + (sign + c.ny[k] * c.ny[k] * a) * c.dy[k] + c.ny[k] * up;
    const float w = -sign * c.nx[k] * c.dx[k] - c.ny[k] * c.dy[k] + c.nz[k] * up;
    c.wx[k] = u, c.wy[k] = v, c.wz[k] = w;
    c.ok[k] = static_cast<float>(u * c.gx[k] + v * c.gy[k] + w * c.gz[k] > 0);
  }
}

// Column k's emitter point (dx, dy, dz from the ray origin): the unit direction (wx, wy, wz),
// the estimate's factor (see Integrator::emitted), the shadow ray's length tFar, and ok = 1
// where the point lights the vertex (in front of both, at a distance).
void weighEmitterPoints(std::size_t n, VertexColumns& c) {
  // The columns are distinct arrays: without saying so, the compiler would need a run-time
  // overlap check per pair of them, more than it tries, and leave the loop scalar.
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    const float distance2 = c.dx[k] * c.dx[k] + c.dy[k] * c.dy[k] + c.dz[k] * c.dz[k];
    const float distance = std::sqrt(distance2), inverse = 1.0f / distance;
    const float u = c.dx[k] * inverse, v = c.dy[k] * inverse, w = c.dz[k] * inverse;
    const float cosP = c.nx[k] * u + c.ny[k] * v + c.nz[k] * w;
    const float facing = -(c.ex[k] * u + c.ey[k] * v + c.ez[k] * w);
    const float cosQ = facing + c.twoSided[k] * (std::abs(facing) - facing);
    const float above = c.gx[k] * u + c.gy[k] * v + c.gz[k] * w;
    // Estimate L cos / (pi pdfLight), weighted pdfLight / (pdfLight + pdfCosine): that is
    // L cos / (pi (pdfLight + pdfCosine)) with densities per solid angle, pdfLight =
    // pdfArea d^2 / cosQ; times cosQ above and below, one division.
    const float cosPOverPi = cosP * kInvPi;
    c.factor[k] = cosPOverPi * cosQ / (c.pdfArea[k] * distance2 + cosPOverPi * cosQ);
    // The shadow ray stops just short of the point, by the same kind of offset as at the
    // origin, so that the emitter itself does not count as in the way.
    c.tFar[k] = distance - std::max(c.offset[k], 1e-4f * distance);
    c.wx[k] = u, c.wy[k] = v, c.wz[k] = w;
    // & and not &&: no branch, so the loop stays SIMD code.
    c.ok[k] = static_cast<float>((distance2 > 0) & (cosP > 0) & (cosQ > 0) & (above > 0));
  }
}

struct PathBatch {
  std::vector<PathState> paths;
  std::vector<std::uint32_t> vertices, nextVertices;  // paths waiting at a vertex
  std::vector<ShadowQuery> shadows;
  std::vector<BounceQuery> bounces;
  VertexColumns columns;
};

class Integrator {
 public:
  Integrator(const Scene& scene, const BakeOptions& options, const RayTracer& tracer)
      : scene_(scene),
        options_(options),
        tracer_(tracer),
        triangles_(records(scene)),
        emitters_(scene, tracer, triangles_),
        sky_(options.skyMap ? SkySampler(*options.skyMap) : SkySampler(EnvironmentMap{})) {
    for (Light light : scene.lights) {
      if (options.lightRadiusOverride >= 0) light.radiusMetres = options.lightRadiusOverride;
      if (options.sunAngleOverrideDegrees >= 0)
        light.angularDiameterRadians = options.sunAngleOverrideDegrees * 3.14159265358979f / 180.0f;
      const bool hasSize = light.type == LightType::Directional ? light.angularDiameterRadians > 0
                                                                : light.radiusMetres > 0;
      (hasSize ? sizedLights_ : exactLights_).push_back(light);
    }
  }

  // Whether anything gives light: a light, an emissive triangle or a sky.
  bool hasLight() const {
    return !exactLights_.empty() || !sizedLights_.empty() || !emitters_.empty() ||
           options_.skyMap != nullptr || options_.skyRadiance != glm::vec3(0.0f);
  }

  // Whether exact() has anything to add: lights without a size.
  bool hasExactPart() const { return !exactLights_.empty(); }

  // The part of E/pi that needs no sampling: lights without a size, one exact ray each from
  // every one of the texel's `count` points, averaged (in order, so the bytes are fixed).
  glm::vec3 exact(const SurfacePoint* points, int count, std::vector<ShadowQuery>& queries,
                  std::uint64_t& shadowRays) const {
    queries.clear();
    for (int k = 0; k < count; ++k)
      punctual(points[k], exactLights_, nullptr, glm::vec3(1.0f), 0, true, queries);
    glm::vec3 sum(0.0f);
    for (const ShadowQuery& q : queries)
      if (!tracer_.occluded(q.ray.origin, q.ray.direction, 0.0f, q.ray.tFar)) sum += q.value;
    shadowRays += queries.size();
    return count == 1 ? sum : sum / static_cast<float>(count);
  }

  // A path for sample s of a texel, drawing from stream s of the texel's seed; the caller
  // sets its vertex (in place) to the texel's point.
  static PathState& startPath(PathBatch& batch, std::uint64_t texelSeed, int s) {
    return batch.paths.emplace_back(texelSeed, static_cast<std::uint64_t>(s));
  }

  std::uint64_t texelSeed(std::uint64_t texelId) const {
    return mix64(options_.seed ^ mix64(texelId));
  }

  // Traces every path of the batch to its end: each path's estimate of the sampled part of E/pi
  // (sized lights, emitters, sky, bounces; lights without a size at the texel are the exact
  // part) lands in its PathState::sums. Light found from the texel's own point is direct, the
  // rest indirect.
  void trace(PathBatch& b, std::uint64_t& shadowRays, std::uint64_t& pathRays) const {
    b.vertices.resize(b.paths.size());
    std::iota(b.vertices.begin(), b.vertices.end(), 0u);
    while (!b.vertices.empty()) {
      b.shadows.clear();
      b.bounces.clear();
      atVertices(b);
      if (!b.shadows.empty())
        tracer_.occluded(&b.shadows[0].ray, b.shadows.size(), sizeof(ShadowQuery));
      for (std::size_t k = 0; k < b.shadows.size(); ++k) {
        const ShadowQuery& q = b.shadows[k];
        if (!q.ray.blocked())
          (q.direct ? b.paths[q.path].sums.direct : b.paths[q.path].sums.indirect) += q.value;
      }
      shadowRays += b.shadows.size();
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

  // Ambient occlusion: the cosine-weighted fraction of the hemisphere not blocked within
  // options.aoDistance, from options.samples rays (a stream of its own, apart from the paths),
  // ray s from points[s mod count] so that a supersampled texel averages over its area.
  float ambientOcclusion(const SurfacePoint* points, int count, std::uint64_t texelId,
                         std::uint64_t& shadowRays) const {
    Random rng(mix64(options_.seed ^ mix64(texelId) ^ 0xA0A0A0A0ull), 0x5EEDull);
    int open = 0, cast = 0;
    for (int s = 0; s < options_.samples; ++s) {
      const SurfacePoint& p = points[s % count];
      const glm::vec3 w = cosineDirection(p.normal, rng);
      if (glm::dot(w, p.geometricNormal) <= 0) continue;  // below the surface: not a direction
      ++cast;
      ++shadowRays;
      if (!tracer_.occluded(p.origin, w, 0.0f, options_.aoDistance)) ++open;
    }
    return cast > 0 ? static_cast<float>(open) / static_cast<float>(cast) : 1.0f;
  }

 private:
  static std::vector<TriangleRecord> records(const Scene& scene) {
    std::vector<TriangleRecord> out(scene.triangles.size());
    tbb::parallel_for(std::size_t(0), scene.triangles.size(), [&](std::size_t t) {
      const glm::uvec3 v = scene.triangles[t];
      const glm::vec3 n = glm::cross(scene.positions[v.y] - scene.positions[v.x],
                                     scene.positions[v.z] - scene.positions[v.x]);
      TriangleRecord& r = out[t];
      if (glm::length(n) > 0) r.faceNormal = glm::normalize(n);
      for (int c = 0; c < 3; ++c) {
        const glm::vec3 vn =
            glm::length(scene.normals[v[c]]) > 0 ? scene.normals[v[c]] : r.faceNormal;
        const auto e = octahedral(vn);
        r.vertexNormals[c][0] = e[0];
        r.vertexNormals[c][1] = e[1];
        // Within 1e-6 of the face normal (0.08 degrees): the face normal stands for it.
        if (!(glm::dot(vn, r.faceNormal) > 1.0f - 1e-6f)) r.flat = false;
      }
      const Material& m = scene.materials[scene.triangleMaterial[t]];
      r.albedo = glm::clamp(glm::vec3(m.baseColorFactor), glm::vec3(0.0f), glm::vec3(1.0f));
      r.emission = m.emission();
      r.doubleSided = m.doubleSided;
      r.albedoTextured = m.baseColorTexture.image >= 0;
      r.emissionTextured = m.emissiveTexture.image >= 0;
    });
    return out;
  }

  // The paths at a vertex (b.vertices): their next-event estimates (shadow rays) and their next
  // rays. Lights without a size at the texel's own point are the exact part, done apart. Each
  // path draws its random numbers in the same order whatever the batch: sized lights, emitter,
  // bounce, sky.
  void atVertices(PathBatch& b) const {
    if (!exactLights_.empty() || !sizedLights_.empty())
      for (std::uint32_t i : b.vertices) {
        PathState& s = b.paths[i];
        const bool direct = s.depth == 0;
        if (!direct && !exactLights_.empty())
          punctual(s.vertex, exactLights_, nullptr, s.throughput, i, false, b.shadows);
        if (!sizedLights_.empty())
          punctual(s.vertex, sizedLights_, &s.rng, s.throughput, i, direct, b.shadows);
      }
    // One pass over the paths gathers what the column stages need, and draws their random
    // numbers: an emitter, a point of it, the bounce's disk point.
    VertexColumns& c = b.columns;
    const std::size_t n = b.vertices.size();
    c.reserveRows(n);
    // These never shrink either (see reserveRows).
    const bool emitters = !emitters_.empty();
    for (std::size_t k = 0; k < n; ++k) {
      PathState& s = b.paths[b.vertices[k]];
      const SurfacePoint& p = s.vertex;
      c.nx[k] = p.normal.x, c.ny[k] = p.normal.y, c.nz[k] = p.normal.z;
      c.gx[k] = p.geometricNormal.x, c.gy[k] = p.geometricNormal.y, c.gz[k] = p.geometricNormal.z;
      c.ox[k] = p.origin.x, c.oy[k] = p.origin.y, c.oz[k] = p.origin.z;
      if (emitters) {
        const std::uint32_t e = emitters_.pick(s.rng.uniform());
        // An emitter does not light itself.
        c.emitter[k] = emitters_[e].triangle == p.triangle ? VertexColumns::kNone : e;
        const glm::vec2 u = s.rng.uniform2();
        c.ba[k] = u.x, c.bb[k] = u.y;
      }
      const glm::vec2 u = s.rng.uniform2();
      c.su[k] = u.x, c.sv[k] = u.y;
    }
    if (emitters) emitted(b);
    if (!sky_.empty())
      for (std::uint32_t i : b.vertices) skyLight(b.paths[i], i, b.paths[i].depth == 0, b.shadows);
    bounceDirections(b);
  }

  // Cosine-distributed next rays (Malley's method: a uniform point of the unit disk, from the
  // concentric map, lifted onto the hemisphere), in the branchless orthonormal basis of Duff et
  // al. 2017 ("Building an Orthonormal Basis, Revisited"). Cosine sampling makes the estimator
  // of E/pi the incoming radiance itself.
  void bounceDirections(PathBatch& b) const {
    VertexColumns& c = b.columns;
    const std::size_t n = b.vertices.size();
    concentricDiskPoints(n, c);
    liftDiskPoints(n, c);
    for (std::size_t k = 0; k < n; ++k)
      if (c.ok[k] != 0.0f) {  // else below the surface: no light
        BounceQuery& q = b.bounces.emplace_back();
        q.ray.set(glm::vec3(c.ox[k], c.oy[k], c.oz[k]), std::numeric_limits<float>::infinity(),
                  glm::vec3(c.wx[k], c.wy[k], c.wz[k]));
        q.path = b.vertices[k];
      }
  }

  // Punctual lights at p, one shadow ray each, their light times `scale`. Without `rng` (lights
  // without a size) the ray is exact; with it, it goes to a random point of the light, so that
  // averaging over samples gives the soft shadow.
  void punctual(const SurfacePoint& p, const std::vector<Light>& lights, Random* rng,
                const glm::vec3& scale, std::uint32_t path, bool direct,
                std::vector<ShadowQuery>& out) const {
    for (const Light& light : lights) {
      glm::vec3 toLight;
      float distance;
      const glm::vec3 e = punctualIrradianceOverPi(light, p.position, p.normal, toLight, distance);
      if (e == glm::vec3(0.0f) || glm::dot(p.geometricNormal, toLight) <= 0) continue;
      glm::vec3 direction = toLight;
      float tFar =
          std::isinf(distance) ? std::numeric_limits<float>::infinity() : distance * (1.0f - 1e-4f);
      if (rng) {
        // A point of a disk facing p: of the light's radius at its distance, or of the sun's
        // angular radius at unit distance.
        const glm::vec2 u = rng->uniform2();
        const float r = std::sqrt(u.x), phi = 6.28318530717958647692f * u.y;
        const glm::vec3 t = glm::normalize(orthogonal(toLight)), b = glm::cross(toLight, t);
        const glm::vec3 onDisk = t * (r * std::cos(phi)) + b * (r * std::sin(phi));
        if (light.type == LightType::Directional) {
          direction =
              glm::normalize(toLight + onDisk * std::tan(0.5f * light.angularDiameterRadians));
        } else {
          const glm::vec3 target = light.position + onDisk * light.radiusMetres;
          const glm::vec3 d = target - p.origin;
          const float length = glm::length(d);
          direction = d / length;
          tFar = length * (1.0f - 1e-4f);
        }
        if (glm::dot(direction, p.geometricNormal) <= 0) continue;
      }
      push(out, p.origin, tFar, direction, path, scale * e, direct);
    }
  }

  glm::vec2 texcoord0(std::uint32_t t, float b1, float b2) const {
    const glm::uvec3 v = scene_.triangles[t];
    return scene_.texcoords0[v.x] * (1.0f - b1 - b2) + scene_.texcoords0[v.y] * b1 +
           scene_.texcoords0[v.z] * b2;
  }

  // Emitted radiance of triangle t at barycentric (b1, b2).
  glm::vec3 emission(std::uint32_t t, float b1, float b2) const {
    const TriangleRecord& r = triangles_[t];
    if (!r.emissionTextured) return r.emission;
    const Material& m = scene_.materials[scene_.triangleMaterial[t]];
    return r.emission * glm::vec3(sampleSrgbTexture(
                            scene_.images[static_cast<std::size_t>(m.emissiveTexture.image)],
                            m.emissiveTexture, texcoord0(t, b1, b2)));
  }

  glm::vec3 albedo(std::uint32_t t, float b1, float b2) const {
    const TriangleRecord& r = triangles_[t];
    if (!r.albedoTextured) return r.albedo;
    const Material& m = scene_.materials[scene_.triangleMaterial[t]];
    const glm::vec3 c = glm::vec3(m.baseColorFactor) *
                        glm::vec3(sampleSrgbTexture(
                            scene_.images[static_cast<std::size_t>(m.baseColorTexture.image)],
                            m.baseColorTexture, texcoord0(t, b1, b2)));
    return glm::clamp(c, glm::vec3(0.0f), glm::vec3(1.0f));
  }

  // One next-event estimate of E/pi from emissive triangles per path at a vertex, weighted by
  // multiple importance sampling (balance heuristic) against the cosine-sampled ray that could
  // hit the same point.
  void emitted(PathBatch& b) const {
    VertexColumns& c = b.columns;
    const std::size_t n = b.vertices.size();
    for (std::size_t k = 0; k < n; ++k) {
      // The emitter and the square point that atVertices drew; a self-lit vertex still gets a
      // point of its emitter, to keep the loop free of branches (its light is dropped below).
      const Emitter& e = emitters_[c.emitter[k] == VertexColumns::kNone ? 0 : c.emitter[k]];
      float a = c.ba[k], bb = c.bb[k];
      // Folded into the triangle without a branch (it goes either way half the time).
      const float fold = a + bb > 1.0f ? 1.0f : 0.0f;
      a += fold * (1.0f - 2.0f * a);
      bb += fold * (1.0f - 2.0f * bb);
      const glm::vec3 q = e.corner + a * e.edge1 + bb * e.edge2;
      // Directions and distances from the lifted origin, which the shadow ray leaves from (it
      // is a hair from the surface point: the difference is far under the sampling noise).
      c.ba[k] = a, c.bb[k] = bb;
      c.dx[k] = q.x - c.ox[k], c.dy[k] = q.y - c.oy[k], c.dz[k] = q.z - c.oz[k];
      c.ex[k] = e.normal.x, c.ey[k] = e.normal.y, c.ez[k] = e.normal.z;
      c.pdfArea[k] = e.pdfArea;
      c.twoSided[k] = e.doubleSided ? 1.0f : 0.0f;
      c.offset[k] = e.offset;
    }
    weighEmitterPoints(n, c);
    for (std::size_t k = 0; k < n; ++k) {
      if (c.emitter[k] == VertexColumns::kNone || c.ok[k] == 0.0f) continue;
      const Emitter* e = &emitters_[c.emitter[k]];
      const std::uint32_t path = b.vertices[k];
      PathState& s = b.paths[path];
      const bool direct = s.depth == 0;
      const glm::vec3 value =
          s.throughput * (e->textured ? emission(e->triangle, c.ba[k], c.bb[k]) : e->emission) *
          c.factor[k];
      if (c.tFar[k] > 0)
        push(b.shadows, glm::vec3(c.ox[k], c.oy[k], c.oz[k]), c.tFar[k],
             glm::vec3(c.wx[k], c.wy[k], c.wz[k]), path, value, direct);
      else
        (direct ? s.sums.direct : s.sums.indirect) += value;
    }
  }

  glm::vec3 skyRadiance(const glm::vec3& w) const {
    return options_.skyMap ? options_.skyMapScale * options_.skyMap->lookup(w)
                           : options_.skyRadiance;
  }

  // One next-event estimate of E/pi from a sky image, its directions drawn in proportion to its
  // radiance, weighted by the balance heuristic against the cosine-sampled ray. A constant sky
  // needs none: cosine sampling is already exact for it but for visibility.
  void skyLight(PathState& s, std::uint32_t path, bool direct,
                std::vector<ShadowQuery>& out) const {
    const SurfacePoint& p = s.vertex;
    float pdfSky = 0.0f;
    const glm::vec2 u = s.rng.uniform2();
    const glm::vec3 w = sky_.sample(u.x, u.y, pdfSky);
    const float cosP = glm::dot(p.normal, w);
    if (!(pdfSky > 0) || cosP <= 0 || glm::dot(p.geometricNormal, w) <= 0) return;
    // (L cos / pi) / pdfSky x pdfSky / (pdfSky + pdfCosine)
    push(out, p.origin, std::numeric_limits<float>::infinity(), w, path,
         s.throughput * skyRadiance(w) * (cosP * kInvPi / (pdfSky + cosP * kInvPi)), direct);
  }

  // What the path's ray along w found: light from the sky or an emitter, and the next vertex.
  // False when the path ends here.
  bool shadeHit(PathState& s, const RayTracer::RayHit& hit) const {
    const glm::vec3& w = hit.ray.direction;
    const int bounce = s.depth++;
    glm::vec3& sum = bounce == 0 ? s.sums.direct : s.sums.indirect;
    SurfacePoint& p = s.vertex;
    if (bounce == 0) ++s.sums.firstRays;
    if (hit.triangle < 0) {
      // With a sky image, weighted against its next-event estimate (balance heuristic).
      float weight = 1.0f;
      if (!sky_.empty()) {
        const float pdfCosine = glm::dot(p.normal, w) * kInvPi;
        weight = pdfCosine / (pdfCosine + sky_.pdf(w));
      }
      sum += s.throughput * skyRadiance(w) * weight;
      return false;
    }
    const auto t = static_cast<std::uint32_t>(hit.triangle);
    const TriangleRecord& record = triangles_[t];
    const bool seesBack = glm::dot(record.faceNormal, w) > 0;
    // Texel validity: a sample point inside geometry sees the back of single-sided faces.
    if (bounce == 0 && seesBack && !record.doubleSided) ++s.sums.backfaceHits;
    const float b1 = hit.u, b2 = hit.v, b0 = 1.0f - b1 - b2;
    // An emitter hit by the cosine-sampled ray: its light, weighted against next-event
    // estimation's chance of sampling the same point (balance heuristic). This is direct light
    // at p, so it counts whatever the bounce limit.
    if (record.emitterPdfArea > 0) {
      const float cosQ =
          record.doubleSided || !seesBack ? std::abs(glm::dot(record.faceNormal, w)) : 0.0f;
      if (cosQ > 0) {
        const float pdfLight = record.emitterPdfArea * hit.ray.tFar * hit.ray.tFar / cosQ;
        const float pdfCosine = glm::dot(p.normal, w) * kInvPi;
        sum += s.throughput * emission(t, b1, b2) * (pdfCosine / (pdfCosine + pdfLight));
      }
    }
    if (bounce >= options_.bounces) return false;
    if (seesBack && !record.doubleSided) return false;  // the back of a single-sided face: black
    s.throughput *= albedo(t, b1, b2);
    // Russian roulette after the second bounce keeps long paths cheap and unbiased.
    if (bounce >= 2) {
      const float keep =
          std::clamp(std::max({s.throughput.r, s.throughput.g, s.throughput.b}), 0.05f, 1.0f);
      if (s.rng.uniform() >= keep) return false;
      s.throughput /= keep;
    }
    // The surface seen: its light towards us is albedo x (E/pi there). The hit point comes from
    // the ray, not the vertices (no memory to wait for); its error, the distance's rounding, is
    // far under the origin offset.
    p.triangle = t;
    p.position = p.origin + hit.ray.tFar * w;
    p.geometricNormal = record.faceNormal;
    if (record.flat) {
      p.normal = record.faceNormal;
    } else {
      p.normal = glm::normalize(fromOctahedral(record.vertexNormals[0]) * b0 +
                                fromOctahedral(record.vertexNormals[1]) * b1 +
                                fromOctahedral(record.vertexNormals[2]) * b2);
      // A shading normal behind its face, mirrored to the front (as texel samples are).
      if (const float behind = glm::dot(p.normal, p.geometricNormal); behind < 0)
        p.normal -= 2.0f * behind * p.geometricNormal;
    }
    if (seesBack) {  // the back of a double-sided face: its other side
      p.geometricNormal = -p.geometricNormal;
      p.normal = -p.normal;
    }
    p.origin = p.position + tracer_.originOffset(p.position) * p.geometricNormal;
    return true;
  }

  const Scene& scene_;
  const BakeOptions& options_;
  const RayTracer& tracer_;
  std::vector<TriangleRecord> triangles_;
  Emitters emitters_;
  // The scene's lights with the options' size overrides: those without a size (one exact shadow
  // ray) and those with one (a random point of the light per sample).
  std::vector<Light> exactLights_, sizedLights_;
  SkySampler sky_;  // empty unless the sky is an image
};

}  // namespace

int samplesPerTexel(const BakeOptions& options) {
  const int subSamples = options.supersample * options.supersample;
  return subSamples > 0 ? (options.samples + subSamples - 1) / subSamples * subSamples
                        : options.samples;
}

BakeResult bake(const Scene& scene, const Atlas& atlas, const BakeOptions& options) {
  if (options.samples < 1 || options.bounces < 0)
    throw Error("bake: samples must be at least 1 and bounces at least 0");
  if (options.supersample < 1 || options.supersample > 16)
    throw Error("bake: supersample must be from 1 to 16");
  // A non-finite size or distance makes rays with infinite or NaN coordinates, which Embree
  // asserts against (or silently misses with) deep in the trace.
  auto finite = [](const char* name, double value) {
    if (!std::isfinite(value))
      throw Error(fmt::format("bake: {} is {}; it must be finite", name, value));
  };
  finite("aoDistance", options.aoDistance);
  finite("lightRadiusOverride", options.lightRadiusOverride);
  finite("sunAngleOverrideDegrees", options.sunAngleOverrideDegrees);
  finite("timeBudgetSeconds", options.timeBudgetSeconds);
  finite("skyMapScale", options.skyMapScale);
  for (int c = 0; c < 3; ++c) finite("skyRadiance", options.skyRadiance[c]);
  if (!(options.aoDistance >= 0))
    throw Error("bake: the ambient-occlusion distance must be 0 (off) or positive");
  if (options.timeBudgetSeconds < 0)
    throw Error("bake: the time budget must be 0 (none) or positive");
  if (!(options.skyRadiance.x >= 0 && options.skyRadiance.y >= 0 && options.skyRadiance.z >= 0))
    throw Error("bake: skyRadiance must not be negative");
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
  // Covered texels, each with its sample point and a texel ID unique over all pages.
  struct Texel {
    std::uint32_t page, index;
    std::uint64_t id;
  };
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
    if (options.aoDistance > 0) assignLarge(page.ambientOcclusion, size, 1.0f);
    for (std::uint32_t i = 0; i < s.triangle.size(); ++i)
      if (s.triangle[i] >= 0) {
        page.covered[i] = 1;
        texels.push_back({p, i, firstId + i});
      }
    firstId += s.triangle.size();
    result.pages.push_back(std::move(page));
  }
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
  std::vector<PathSums> sampledSum;
  assignLarge(sampledSum, texels.size(), PathSums{});
  // Integration starts here: what came before sets up its input and output (texel samples, the
  // pages' and texels' buffers: allocation, whose first touch of fresh memory costs page faults,
  // about 10 us per 4 KiB page on the 2-core test machine, but traces no ray).
  const auto integrateStart = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - integrateStart).count();
  };
  // A texel's points: its sub-samples when supersampled, else its centre.
  const int pointsPerTexel = options.supersample * options.supersample;
  auto pointOf = [&](const Texel& t, int k, SurfacePoint& point) {
    const TexelSamples& s = samples[t.page];
    const std::size_t j = static_cast<std::size_t>(t.index) * pointsPerTexel + k;
    // Every sub-sample of a covered texel has a triangle (the centre's own touches the texel);
    // the centre stands in should one not.
    if (s.subTriangle.empty() || s.subTriangle[j] < 0)
      setSurfacePoint(point, tracer, s.position[t.index], s.normal[t.index],
                      s.geometricNormal[t.index], static_cast<std::uint32_t>(s.triangle[t.index]));
    else
      setSurfacePoint(point, tracer, s.subPosition[j], s.subNormal[j], s.subGeometricNormal[j],
                      static_cast<std::uint32_t>(s.subTriangle[j]));
  };
  auto pointsOf = [&](const Texel& t, std::vector<SurfacePoint>& points) {
    points.resize(static_cast<std::size_t>(pointsPerTexel));
    for (int k = 0; k < pointsPerTexel; ++k) pointOf(t, k, points[static_cast<std::size_t>(k)]);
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
  if (integrator.hasExactPart() || options.aoDistance > 0)
    forEachTexel([&](const Texel& t, const SurfacePoint* points, int count, std::uint64_t& shadow,
                     std::uint64_t&) {
      thread_local std::vector<ShadowQuery> queries;  // reused by the thread's texels
      const std::size_t k = static_cast<std::size_t>(&t - texels.data());
      if (!exactPart.empty()) exactPart[k] = integrator.exact(points, count, queries, shadow);
      if (options.aoDistance > 0)
        result.pages[t.page].ambientOcclusion[t.index] =
            integrator.ambientOcclusion(points, count, t.id, shadow);
    });
  // Whole rounds of sub-samples per pass, so that a bake stopped by its time budget still
  // weighs every part of each texel the same.
  const int requestedPass =
      std::max(1, options.samplesPerPass > 0 ? options.samplesPerPass : (options.samples + 7) / 8);
  const int passSize = (requestedPass + pointsPerTexel - 1) / pointsPerTexel * pointsPerTexel;
  // Paths per batch: enough independent paths to overlap, few enough that a batch's state
  // stays in the core's caches.
  constexpr std::size_t kBatchPaths = 1024;
  // A batch per thread, kept over chunks and passes: its buffers reach their size once, where
  // a batch per chunk grew them again (allocations, copies) every 256 texels.
  tbb::enumerable_thread_specific<PathBatch> batches;
  int done = 0;
  while (done < options.samples) {
    const int first = done, last = std::min(options.samples, done + passSize);
    const auto perTexel = static_cast<std::size_t>(last - first);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, texels.size(), 256),
        [&](const tbb::blocked_range<std::size_t>& range) {
          setTracingFloatMode();
          std::uint64_t shadow = 0, path = 0;
          PathBatch& batch = batches.local();
          for (std::size_t k0 = range.begin(); k0 != range.end();) {
            batch.paths.clear();
            std::size_t k = k0;
            for (; k != range.end() && (k == k0 || batch.paths.size() + perTexel <= kBatchPaths);
                 ++k) {
              const std::uint64_t seed = integrator.texelSeed(texels[k].id);
              for (int s = first; s < last; ++s)
                pointOf(texels[k], s % pointsPerTexel,
                        Integrator::startPath(batch, seed, s).vertex);
            }
            integrator.trace(batch, shadow, path);
            // Each texel's paths, added in sample order.
            for (std::size_t j = k0; j != k; ++j)
              for (std::size_t s = 0; s < perTexel; ++s) {
                const PathSums& from = batch.paths[(j - k0) * perTexel + s].sums;
                PathSums& to = sampledSum[j];
                to.direct += from.direct;
                to.indirect += from.indirect;
                to.backfaceHits += from.backfaceHits;
                to.firstRays += from.firstRays;
              }
            k0 = k;
          }
          shadowRays += shadow;
          pathRays += path;
        });
    done = last;
    if (options.progress) options.progress(BakeProgress{done, options.samples, elapsed()});
    if (options.timeBudgetSeconds > 0 && elapsed() >= options.timeBudgetSeconds) break;
  }
  for (std::size_t k = 0; k < texels.size(); ++k) {
    LightmapPage& page = result.pages[texels[k].page];
    const PathSums& sums = sampledSum[k];
    const glm::vec3 sampled = (sums.direct + sums.indirect) / static_cast<float>(done);
    page.irradianceOverPi[texels[k].index] =
        (exactPart.empty() ? glm::vec3(0.0f) : exactPart[k]) + sampled;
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

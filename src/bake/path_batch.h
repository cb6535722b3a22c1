// The wavefront: paths traced together, a bounce at a time. Every path's shading is done, then
// all their rays are traced, then all hits are shaded. Shading independent paths back to back
// lets the processor overlap their latencies (square roots, divisions, cache misses), where one
// path at a time waits on each; the tracing loops are then as tight as a bare Embree loop. Each
// path's sums depend on its own random stream alone, so a batch of any make-up gives the same
// bytes.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "bake/surface.h"
#include "core/random.h"
#include "trace/ray_tracer.h"

namespace lightbake {

// What a texel's paths add up to (E/pi, linear RGB).
struct PathSums {
  glm::vec3 direct{0.0f};    // light arriving straight from a light, an emitter or the sky
  glm::vec3 indirect{0.0f};  // light that bounced at least once on the way
  std::uint32_t backfaceHits = 0, firstRays = 0;  // first-vertex rays, and those seeing a back face
};

// What a value v of E/pi arriving along unit w at a point of unit normal n adds to
// PathState::moments: lum(v) / cos(w, n) x (1, w). Nothing for a direction at or below the
// horizon, which brings no light (v is cosine-weighted).
inline void addMoments(glm::vec4& moments, float valueLuminance, const glm::vec3& w,
                       const glm::vec3& n) {
  const float c = glm::dot(w, n);
  if (!(c > 1e-6f) || !(valueLuminance > 0.0f)) return;
  const float weight = valueLuminance / c;
  moments += glm::vec4(weight, weight * w);
}

// One path of a batch, between two of its rays.
struct PathState {
  PathState(std::uint64_t seed, std::uint64_t stream) : rng(seed, stream) {}
  SurfacePoint vertex;
  Random rng;
  glm::vec3 throughput{1.0f};
  PathSums sums;  // this path's own
  int depth = 0;  // rays traced from its vertices so far: 0 at the texel
  // With BakeOptions::directional: the luminance of the light arriving at the texel's point
  // straight from a direction w (next-event estimates and what its first ray found), each
  // value v weighed by 1 / cos(w, normal): (sum of lum(v) / cos, sum of lum(v) w / cos), the
  // radiance's M0 and M1 (bake.h, LightmapPage::directional) up to a common factor. The light
  // arriving through the first ray after a bounce is added by the bake at the path's end, from
  // the first ray's direction and its cosine with the texel's normal (0: no first ray). Kept
  // out of PathSums, which the bake keeps per texel: a flat bake holds no more than before.
  glm::vec4 moments{0.0f};
  glm::vec3 firstDirection{0.0f};
  float firstCosine = 0.0f;
};

// A shadow ray and the light it brings to its path's sums when nothing is in the way.
struct ShadowQuery {
  // Left uninitialized, as pushShadowQuery writes every field: emplace_back() would zero them
  // first.
  ShadowQuery() {}
  RayTracer::Ray ray;  // first, so that the queries go to RayTracer::occluded as they are
  std::uint32_t path;  // index in PathBatch::paths
  glm::vec3 value;     // E/pi it brings, throughput included
  bool direct;         // to PathSums::direct, else indirect
};

// Queries are written field by field into their slot: built apart and copied in, they would make
// the processor reload wide words of just-written narrow stores (a store-forwarding stall) per ray.
inline void pushShadowQuery(std::vector<ShadowQuery>& out, const glm::vec3& origin, float tFar,
                            const glm::vec3& direction, std::uint32_t path, const glm::vec3& value,
                            bool direct) {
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

// The vertices of a batch in columns (structure of arrays), row k for the batch's k-th waiting
// path, for the stages of a vertex that are plain arithmetic over all of them: written so, each
// stage is a short loop of independent iterations that the compiler turns into SIMD code and the
// core overlaps, where one long loop body per vertex kept one vertex in flight at a time.
struct VertexColumns {
  // Scratch used by two stages in turn, one column set under two names: the emitter stage's
  // vector from the ray origin to the emitter point (metres), then the bounce stage's point of
  // the unit disk and its squared radius.
  float *toEmitterX, *toEmitterY, *toEmitterZ;
  float *diskX, *diskY, *diskRadius2;  // the same columns as toEmitterX, Y, Z
  // The vertex, gathered from its path: unit shading and geometric normals, ray origin.
  float *normalX, *normalY, *normalZ;
  float *geometricNormalX, *geometricNormalY, *geometricNormalZ;
  float *originX, *originY, *originZ;
  // The bounce's uniform point of the unit square, which the concentric map takes to the disk.
  float *squareU, *squareV;
  // The emitter picked: its unit normal, pdf per unit area, 1 where double-sided (else 0), and
  // the origin offset its shadow rays stop short by.
  float *emitterNormalX, *emitterNormalY, *emitterNormalZ;
  float *emitterPdfArea, *emitterTwoSided, *emitterOffset;
  // Results: a unit direction (to the emitter point, or the bounce's); the emitter estimate's
  // E/pi per unit of emitted radiance (Integrator::emitted); the shadow ray's length; and 1
  // where the direction is usable (else 0): an emitter point that lights the vertex, a bounce
  // above the surface.
  float *directionX, *directionY, *directionZ;
  float *estimatePerRadiance, *shadowLength, *usable;
  // The emitter point's barycentrics (of corners 1 and 2): uniforms, then folded.
  float *emitterB1, *emitterB2;
  std::uint32_t* emitter;  // the emitter picked, or kNoEmitter for one that would light itself
  static constexpr std::uint32_t kNoEmitter = 0xFFFFFFFFu;
  static constexpr std::size_t kColumns = 29;

  // At least n rows. Columns never shrink: grown again from a shorter size, they would be
  // zeroed, work for nothing that every bounce's fewer paths would repeat.
  void reserveRows(std::size_t n) {
    if (rows_ >= n) return;
    // The columns share one block, each starting kColumnStagger bytes further on modulo 4 KiB
    // than the one before: columns of a power-of-two size, as separate allocations, sit a
    // multiple of 4 KiB apart, and then a store to row k of one and a load from row k of another
    // look alike to the core's memory disambiguation (which compares the low 12 address bits):
    // the load waits for the store ("4K aliasing"). The bake's speed would then depend on where
    // the allocator put them, by up to 20% from run to run.
    constexpr std::size_t kPage = 4096;  // bytes the disambiguation compares, modulo
    // 144 bytes: the 29 columns' starts spread over the 4 KiB (k x 144 up to 4032), each pair at
    // least two cache lines apart; a multiple of 16, so that every column is SIMD-aligned.
    constexpr std::size_t kColumnStagger = 144;
    constexpr std::size_t kCacheLine = 64;  // bytes
    const std::size_t pitch = (n * sizeof(float) + kPage - 1) / kPage * kPage + kColumnStagger;
    storage_.assign(kColumns * pitch + kCacheLine, 0);
    char* base = storage_.data();
    base += (kCacheLine - reinterpret_cast<std::uintptr_t>(base) % kCacheLine) % kCacheLine;
    // In block order: the order sets each column's offset, and so which pairs of columns
    // stay apart.
    float** columns[kColumns - 1] = {
        &toEmitterX,       &toEmitterY,     &toEmitterZ,       &normalX,
        &normalY,          &normalZ,        &geometricNormalX, &geometricNormalY,
        &geometricNormalZ, &originX,        &originY,          &originZ,
        &squareU,          &squareV,        &emitterNormalX,   &emitterNormalY,
        &emitterNormalZ,   &emitterPdfArea, &emitterTwoSided,  &emitterOffset,
        &directionX,       &directionY,     &directionZ,       &estimatePerRadiance,
        &shadowLength,     &usable,         &emitterB1,        &emitterB2};
    for (std::size_t j = 0; j + 1 < kColumns; ++j)
      *columns[j] = reinterpret_cast<float*>(base + j * pitch);
    emitter = reinterpret_cast<std::uint32_t*>(base + (kColumns - 1) * pitch);
    diskX = toEmitterX, diskY = toEmitterY, diskRadius2 = toEmitterZ;
    rows_ = n;
  }

 private:
  std::vector<char> storage_;
  std::size_t rows_ = 0;
};

// A batch's paths and the buffers of their stages; one per thread, reused, so that they reach
// their size once.
struct PathBatch {
  std::vector<PathState> paths;
  std::vector<std::uint32_t> vertices, nextVertices;  // paths waiting at a vertex
  std::vector<ShadowQuery> shadows;
  std::vector<BounceQuery> bounces;
  VertexColumns columns;
};

}  // namespace lightbake

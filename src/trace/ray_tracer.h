// The Embree 3 scene over all non-degenerate triangles of a Scene. Materials with alphaMode MASK
// let rays through where their base colour's alpha is below the cutoff. The Scene must outlive
// the tracer.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

#include "trace/recorded_ray.h"

namespace lightbake {

class RayTracer {
 public:
  // `bake`: the bake's view of the scene, without the triangles of instances whose castShadows
  // is off (scene.h); else every triangle (what a camera sees).
  explicit RayTracer(const Scene& scene, bool bake = false);
  ~RayTracer();
  RayTracer(const RayTracer&) = delete;
  RayTracer& operator=(const RayTracer&) = delete;

  // Is anything hit between origin + tNear * direction and origin + tFar * direction?
  // Thread-safe.
  bool occluded(const glm::vec3& origin, const glm::vec3& direction, float tNear, float tFar) const;

  // The nearest hit: Scene triangle index (or -1) and its distance.
  struct Hit {
    std::int32_t triangle = -1;
    float distance = 0.0f;
    glm::vec2 barycentric{0.0f};  // of corners 1 and 2
  };
  Hit intersect(const glm::vec3& origin, const glm::vec3& direction, float tNear, float tFar) const;

  // A ray of the batch calls, laid out as Embree's RTCRay (checked in the .cpp), so that those
  // calls hand the caller's records to Embree in place, nothing copied: from origin along
  // direction, from 0 to tFar. set() writes every field.
  struct alignas(16) Ray {
    glm::vec3 origin;
    float tNear;
    glm::vec3 direction;
    float time;
    float tFar;  // occluded(): -infinity when something is in the way
    std::uint32_t mask, id, flags;
    void set(const glm::vec3& from, float length, const glm::vec3& along) {
      origin = from;
      tNear = 0.0f;
      direction = along;
      time = 0.0f;
      tFar = length;
      mask = kEveryGeometryMask;
      id = 0;
      flags = 0;
    }
    bool blocked() const { return tFar < 0.0f; }
  };
  // A ray and its nearest hit, laid out as Embree's RTCRayHit. After intersect(): triangle is
  // the Scene triangle hit, or -1, ray.tFar its distance, (u, v) the barycentrics of corners
  // 1 and 2. set() readies it.
  struct alignas(16) RayHit {
    Ray ray;
    glm::vec3 hitNormal;  // Embree's, unnormalized; unused
    float u, v;
    std::int32_t triangle;  // Embree's primitive ID, made the Scene triangle by intersect()
    std::uint32_t geometry, instance;
    void set(const glm::vec3& from, float length, const glm::vec3& along) {
      ray.set(from, length, along);
      geometry = instance = 0xFFFFFFFFu;  // RTC_INVALID_GEOMETRY_ID
    }
  };
  // occluded and intersect over n records at once, record k at byte offset k x stride from
  // `rays` (a caller's records that begin with a Ray or RayHit go as they are), traced in place.
  // One loop with Embree's scene and context at hand, as a bare loop over the same rays has
  // them, where a call per ray paid its way in and out. Thread-safe.
  void occluded(Ray* rays, std::size_t n, std::size_t stride) const;
  void intersect(RayHit* rays, std::size_t n, std::size_t stride) const;

  // A distance that lifts a ray's origin off a surface near `p` without self-hits, for any
  // scene size: float rounding grows with the coordinates' magnitude.
  // Inline: the bake asks it several times per path vertex.
  float originOffset(const glm::vec3& p) const {
    const float magnitude = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    return std::max(minimumOffset_, kOffsetPerMagnitude * magnitude);
  }
  // Float spacing near a coordinate x is x 2^-23 (1.2e-7 x): this is some 30 of those, room for
  // the rounding of a hit point computed along a ray and of the triangle's own vertices.
  static constexpr float kOffsetPerMagnitude = 4e-6f;
  // Scale-free floor of the offset: this share of the scene's bounding-box diagonal, which is
  // taken to be at least kMinimumDiagonal (metres) so that a scene of one point has an offset.
  static constexpr float kMinimumOffsetPerDiagonal = 1e-5f;
  static constexpr float kMinimumDiagonal = 1e-6f;
  // Embree's ray mask that every geometry passes.
  static constexpr std::uint32_t kEveryGeometryMask = 0xFFFFFFFFu;

  // Benchmarks: record every ray traced from now on (per thread, gathered by takeRecorded).
  void startRecording();
  std::vector<RecordedRay> takeRecorded();

  struct Impl;  // public so Embree's filter callback can reach it; defined in the .cpp

 private:
  // When recording, appends the batch's rays to this thread's record.
  void record(const Ray* rays, std::size_t n, std::size_t stride, bool occlusion) const;

  std::unique_ptr<Impl> impl_;
  float minimumOffset_ = kMinimumOffsetPerDiagonal;  // kMinimumOffsetPerDiagonal x diagonal
};

// Embree traversal wants flush-to-zero and denormals-are-zero on every thread that traces. A
// guard sets them for its scope and puts the thread's mode back after: a task that traces runs
// on a pool thread that later runs other stages' tasks (the denoiser's rows), and with the mode
// left on, their results would depend on which thread ran which row.
class TracingFloatMode {
 public:
  TracingFloatMode();
  ~TracingFloatMode();
  TracingFloatMode(const TracingFloatMode&) = delete;
  TracingFloatMode& operator=(const TracingFloatMode&) = delete;

 private:
  unsigned int savedControl_;  // MXCSR as it was
};

}  // namespace lightbake

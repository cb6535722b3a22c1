// What the integrator knows of a surface: per triangle, the record a path reads at a hit; per
// path vertex, the point its rays leave from.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

#include "trace/ray_tracer.h"

namespace lightbake {

// What a path needs of a triangle it hits, in one cache line: a hit then misses the cache once,
// where the material (a large struct), the index buffer and three vertices' normals cost several
// dependent misses on a large scene.
struct alignas(64) TriangleRecord {
  glm::vec3 faceNormal{0.0f, 0.0f, 1.0f};  // unit geometric normal
  // Density per unit area (1/m^2) of next-event estimation picking a point here; 0: emits
  // nothing. Set by Emitters.
  float emitterPdfArea = 0.0f;
  glm::vec3 albedo{1.0f};                 // baseColorFactor, clamped; unused when albedoTextured
  glm::vec3 emission{0.0f};               // emissiveFactor x strength; unused when emissionTextured
  std::int16_t vertexNormals[3][2] = {};  // octahedral (sampling.h); unused when flat
  bool doubleSided = false, albedoTextured = false, emissionTextured = false;
  bool flat = true;  // the vertex normals are the face normal
  // false: light does not bounce off it (PrimitiveInstance::contributeGI): paths end here.
  bool bounces = true;
};

// One record per Scene triangle (emitterPdfArea left 0).
std::vector<TriangleRecord> triangleRecords(const Scene& scene);

// A point that light arrives at: a texel's sample, or a path's vertex.
struct SurfacePoint {
  glm::vec3 position, normal, geometricNormal;  // normals unit, on the side light arrives from
  glm::vec3 origin;  // where rays leave from: position lifted off the surface along geometricNormal
  std::uint32_t triangle;
};

// Fills `p` in place: built by value and copied, a point's narrow stores would be reloaded as
// wide words (a store-forwarding stall) on every path started.
inline void setSurfacePoint(SurfacePoint& p, const RayTracer& tracer, const glm::vec3& position,
                            const glm::vec3& normal, const glm::vec3& geometricNormal,
                            std::uint32_t triangle) {
  p.position = position;
  p.normal = normal;
  p.geometricNormal = geometricNormal;
  p.origin = position + tracer.originOffset(position) * geometricNormal;
  p.triangle = triangle;
}

}  // namespace lightbake

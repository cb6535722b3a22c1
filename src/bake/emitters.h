// Emissive triangles as area lights for next-event estimation: one record per emitter and an
// alias table that picks them in proportion to their power.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

#include "bake/sampling.h"
#include "bake/surface.h"
#include "trace/ray_tracer.h"

namespace lightbake {

// An emissive triangle as next-event estimation samples it.
struct Emitter {
  glm::vec3 corner, edge1, edge2;  // metres: a point of it is corner + a edge1 + b edge2
  glm::vec3 normal;                // unit, the face's
  // Density per unit area (1/m^2) of picking a point of it: its share of the power over its
  // area.
  float pdfArea = 0.0f;
  glm::vec3 emission;  // radiance: emissiveFactor x strength; times the texture where textured
  // The origin offset (RayTracer::originOffset, metres) of its farthest-out corner, at least
  // that of any of its points: shadow rays stop this short of it.
  float offset = 0.0f;
  std::uint32_t triangle = 0;  // Scene triangle
  bool doubleSided = false, textured = false;
};

// The scene's emissive triangles (luminance of the emission above 0, not degenerate), each
// picked with probability power / total power, power being luminance x area (x 2 when it
// emits from both sides).
class Emitters {
 public:
  // Sets records[t].emitterPdfArea of every emitter t; reads their face normals.
  Emitters(const Scene& scene, const RayTracer& tracer, std::vector<TriangleRecord>& records);

  bool empty() const { return emitters_.empty(); }
  // An emitter drawn in proportion to its power from one uniform u in [0, 1).
  std::uint32_t pick(float u) const { return table_.pick(u); }
  const Emitter& operator[](std::uint32_t i) const { return emitters_[i]; }

 private:
  std::vector<Emitter> emitters_;
  AliasTable table_;
};

}  // namespace lightbake

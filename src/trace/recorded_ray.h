// A ray as the bake traced it, for benchmarks that replay the same rays (bake/bake_bench.h).
#pragma once

#include <glm/glm.hpp>

namespace lightbake {

struct RecordedRay {
  glm::vec3 origin, direction;  // metres; direction unit
  float tFar;                   // metres along direction
  bool occlusion;               // occlusion query (else closest hit)
};

}  // namespace lightbake

// Hidden pieces (hidden_pieces.cpp): what contact cuts leave enclosed in solid geometry, the floor
// under a box, gets no chart.
//
// Contract: hideEnclosedPieces reads a scene after cutAtContacts (its contact edges), sets
// Scene::triangleHidden (empty when nothing is hidden) and returns what it hid; deterministic (the
// result depends only on the scene). Throws Error when Embree cannot start.
#pragma once

#include <cstdint>

#include <lightbake/scene.h>

namespace lightbake {

struct HiddenPieces {
  std::uint32_t pieces = 0;
  std::uint32_t triangles = 0;
  double area = 0.0;  // square metres
};

HiddenPieces hideEnclosedPieces(Scene& scene);

}  // namespace lightbake

// Texture lookups for light transport: base colour and emission at a surface point.
#pragma once

#include <cmath>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

namespace lightbake {

inline float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// Bilinear lookup of an 8-bit sRGB-encoded texture at glTF UV (origin top left), decoded to
// linear RGB (alpha stays linear). Wrap modes as the sampler says.
glm::vec4 sampleSrgbTexture(const Image& image, const TextureRef& ref, glm::vec2 uv);

}  // namespace lightbake

// Rendered images out: the tone curve, PNG and EXR bytes.
#include <algorithm>
#include <cmath>

#include <lightbake/encode.h>
#include <lightbake/render.h>

#include "core/image.h"
#include "core/texture.h"

namespace lightbake {

glm::vec3 toneMapAces(const glm::vec3& radiance) {
  const glm::vec3 x = glm::max(radiance, glm::vec3(0.0f));
  const glm::vec3 mapped = x * (2.51f * x + 0.03f) / (x * (2.43f * x + 0.59f) + 0.14f);
  return glm::clamp(mapped, glm::vec3(0.0f), glm::vec3(1.0f));
}

std::vector<std::uint8_t> encodeRenderPng(const RenderResult& image) {
  std::vector<std::uint8_t> bytes(image.display.size() * 3);
  for (std::size_t i = 0; i < image.display.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const float v = std::clamp(image.display[i][c], 0.0f, 1.0f);
      bytes[3 * i + c] = static_cast<std::uint8_t>(std::lround(linearToSrgb(v) * 255.0f));
    }
  return encodePng(image.width, image.height, 3, bytes.data());
}

std::vector<std::uint8_t> encodeRenderExr(const RenderResult& image) {
  return encodeExrHalf(image.width, image.height, image.linear);
}

}  // namespace lightbake

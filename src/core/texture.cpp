#include "core/texture.h"

#include <array>

namespace lightbake {

const std::uint8_t* nearestTexel(const Image& image, const TextureRef& ref, glm::vec2 uv) {
  if (image.width <= 0 || image.height <= 0) return nullptr;
  const float fx = std::floor(uv.x * static_cast<float>(image.width));
  const float fy = std::floor(uv.y * static_cast<float>(image.height));
  if (!std::isfinite(fx) || !std::isfinite(fy)) return nullptr;
  const int x = wrapTexelIndex(static_cast<int>(std::fmod(fx, 1048576.0f)), image.width, ref.wrapS);
  const int y =
      wrapTexelIndex(static_cast<int>(std::fmod(fy, 1048576.0f)), image.height, ref.wrapT);
  return &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
}

glm::vec4 sampleSrgbTexture(const Image& image, const TextureRef& ref, glm::vec2 uv) {
  // Four pow() calls per texel dominate a lookup; the table holds the very same values.
  static const auto kLinearOfByte = [] {
    std::array<float, 256> table{};
    for (int i = 0; i < 256; ++i) table[i] = srgbToLinear(static_cast<float>(i) / 255.0f);
    return table;
  }();
  return sampleBilinear(image, ref, uv, [](const std::uint8_t* p) {
    return glm::vec4(kLinearOfByte[p[0]], kLinearOfByte[p[1]], kLinearOfByte[p[2]], p[3] / 255.0f);
  });
}

}  // namespace lightbake

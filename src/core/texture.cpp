#include "core/texture.h"

#include <algorithm>

namespace lightbake {

namespace {

int wrap(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::ClampToEdge:
      return std::clamp(i, 0, n - 1);
    case WrapMode::MirroredRepeat: {
      const int period = 2 * n;
      int m = i % period;
      if (m < 0) m += period;
      return m < n ? m : period - 1 - m;
    }
    default: {
      int m = i % n;
      return m < 0 ? m + n : m;
    }
  }
}

}  // namespace

glm::vec4 sampleSrgbTexture(const Image& image, const TextureRef& ref, glm::vec2 uv) {
  if (image.width <= 0 || image.height <= 0) return glm::vec4(1.0f);
  const float fx = uv.x * static_cast<float>(image.width) - 0.5f;
  const float fy = uv.y * static_cast<float>(image.height) - 0.5f;
  if (!std::isfinite(fx) || !std::isfinite(fy)) return glm::vec4(1.0f);
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float tx = fx - x0f, ty = fy - y0f;
  // Keep the integer part in range before converting (UVs can tile far outside [0,1]).
  const auto x0 = static_cast<int>(std::fmod(x0f, 1048576.0f));
  const auto y0 = static_cast<int>(std::fmod(y0f, 1048576.0f));
  auto texel = [&](int x, int y) {
    const int xi = wrap(x, image.width, ref.wrapS), yi = wrap(y, image.height, ref.wrapT);
    const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(yi) * image.width + xi) * 4];
    return glm::vec4(srgbToLinear(p[0] / 255.0f), srgbToLinear(p[1] / 255.0f),
                     srgbToLinear(p[2] / 255.0f), p[3] / 255.0f);
  };
  const glm::vec4 a = glm::mix(texel(x0, y0), texel(x0 + 1, y0), tx);
  const glm::vec4 b = glm::mix(texel(x0, y0 + 1), texel(x0 + 1, y0 + 1), tx);
  return glm::mix(a, b, ty);
}

}  // namespace lightbake

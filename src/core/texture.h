// Texture lookups: base colour and emission at a surface point for light transport, light maps
// for the renderer.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

namespace lightbake {

// The sRGB transfer functions (IEC 61966-2-1), on values in [0, 1].
inline float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

inline float linearToSrgb(float v) {
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

// Texel index `i` of a row or column of `n` texels under the sampler's wrap mode.
inline int wrapTexelIndex(int i, int n, WrapMode mode) {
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

// Bilinear lookup at glTF UV (origin top left) over a width x height grid of texels with the
// sampler's wrap modes; `texel(x, y)` gives the (decoded) value of one. Zero-sized grids and
// non-finite UVs give `fallback`.
template <typename Value, typename Texel>
Value bilinearLookup(int width, int height, const TextureRef& ref, glm::vec2 uv, Texel texel,
                     Value fallback) {
  if (width <= 0 || height <= 0) return fallback;
  const float fx = uv.x * static_cast<float>(width) - 0.5f;
  const float fy = uv.y * static_cast<float>(height) - 0.5f;
  if (!std::isfinite(fx) || !std::isfinite(fy)) return fallback;
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float tx = fx - x0f, ty = fy - y0f;
  // Keep the integer part in range before converting (UVs can tile far outside [0,1]).
  const auto x0 = static_cast<int>(std::fmod(x0f, 1048576.0f));
  const auto y0 = static_cast<int>(std::fmod(y0f, 1048576.0f));
  auto at = [&](int x, int y) -> Value {
    return texel(wrapTexelIndex(x, width, ref.wrapS), wrapTexelIndex(y, height, ref.wrapT));
  };
  const Value a = glm::mix(at(x0, y0), at(x0 + 1, y0), tx);
  const Value b = glm::mix(at(x0, y0 + 1), at(x0 + 1, y0 + 1), tx);
  return glm::mix(a, b, ty);
}

// Bilinear lookup of an 8-bit image. Each of the four texels is decoded first
// (`decode(const std::uint8_t* rgba) -> glm::vec4`), as a GPU does for sRGB textures, so that
// non-linear encodings filter correctly. An image without pixels or a non-finite UV gives 1.
template <typename Decode>
glm::vec4 sampleBilinear(const Image& image, const TextureRef& ref, glm::vec2 uv, Decode decode) {
  return bilinearLookup(
      image.width, image.height, ref, uv,
      [&](int x, int y) {
        return decode(&image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4]);
      },
      glm::vec4(1.0f));
}

// The RGBA8 texel nearest to glTF UV `uv`, with the sampler's wrap modes; null for an image
// without pixels or a non-finite UV.
const std::uint8_t* nearestTexel(const Image& image, const TextureRef& ref, glm::vec2 uv);

// Bilinear lookup of an 8-bit sRGB-encoded texture, decoded to linear RGB (alpha stays linear).
glm::vec4 sampleSrgbTexture(const Image& image, const TextureRef& ref, glm::vec2 uv);

}  // namespace lightbake

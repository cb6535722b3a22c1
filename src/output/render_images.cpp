// A rendered image as a file (output.h): 8-bit sRGB PNG of the display values, half-float
// OpenEXR of the linear radiance.
#include <algorithm>
#include <cmath>

#include <lightbake/encode.h>
#include <lightbake/output.h>

#include "core/image.h"
#include "core/texture.h"

namespace lightbake {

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

#include <lightbake/encode.h>

#include <algorithm>
#include <cmath>

#include <ImfArray.h>
#include <ImfIO.h>
#include <ImfRgbaFile.h>
#include <ImfStdIO.h>

#include "core/image.h"

namespace lightbake {

std::vector<std::uint8_t> encodeExrHalf(int width, int height, const std::vector<glm::vec3>& rgb) {
  std::vector<Imf::Rgba> pixels(static_cast<std::size_t>(width) * height);
  for (std::size_t i = 0; i < pixels.size(); ++i)
    pixels[i] = Imf::Rgba(rgb[i].r, rgb[i].g, rgb[i].b, 1.0f);
  Imf::StdOSStream stream;
  {
    Imf::RgbaOutputFile file(stream, Imf::Header(width, height), Imf::WRITE_RGBA);
    file.setFrameBuffer(pixels.data(), 1, static_cast<std::size_t>(width));
    file.writePixels(height);
  }
  const std::string bytes = stream.str();
  return std::vector<std::uint8_t>(bytes.begin(), bytes.end());
}

float lightmapScale(const std::vector<const std::vector<glm::vec3>*>& pages) {
  float scale = 0.0f;
  for (const auto* page : pages)
    for (const glm::vec3& v : *page)
      if (std::isfinite(v.r + v.g + v.b)) scale = std::max({scale, v.r, v.g, v.b});
  return scale > 0 ? scale : 1.0f;
}

std::vector<std::uint8_t> encodeLightmapPng(int width, int height,
                                            const std::vector<glm::vec3>& rgb, float scale) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(width) * height * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const float v = std::clamp(rgb[i][c] / scale, 0.0f, 1.0f);
      bytes[3 * i + c] = static_cast<std::uint8_t>(std::lround(v * 255.0f));
    }
  return encodePng(width, height, 3, bytes.data());
}

std::vector<std::uint8_t> encodeValidityPng(int width, int height,
                                            const std::vector<std::uint8_t>& covered,
                                            const std::vector<std::uint8_t>& valid) {
  std::vector<std::uint8_t> grey(static_cast<std::size_t>(width) * height, 0);
  for (std::size_t i = 0; i < grey.size(); ++i) {
    const bool isCovered = i < covered.size() && covered[i] != 0;
    const bool isValid = i < valid.size() && valid[i] != 0;
    grey[i] = isValid ? 255 : isCovered ? 128 : 0;
  }
  return encodePng(width, height, 1, grey.data());
}

}  // namespace lightbake

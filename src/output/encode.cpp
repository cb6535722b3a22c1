// Light-map and float image encodings (encode.h): OpenEXR half float (OpenEXR's RgbaOutputFile),
// Radiance RGBE (stb_image_write), and the 8-bit PNG encodings with R2 ordered dithering
// (Roberts 2018, "The Unreasonable Effectiveness of Quasirandom Sequences").
#include <lightbake/encode.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include <ImfArray.h>
#include <ImfIO.h>
#include <ImfRgbaFile.h>
#include <ImfStdIO.h>
#include <stb_image_write.h>

#include <lightbake/error.h>

#include "core/check.h"
#include "core/image.h"
#include "core/math.h"

namespace lightbake {
namespace {

// RGBE and 8-bit codes have no negative, infinite or NaN values: those become 0 (NaN, negative)
// or the top of the range (infinity), never undefined behaviour in a float-to-int cast.
double unitInterval(double x) {
  if (!(x > 0.0)) return 0.0;
  return x < 1.0 ? x : 1.0;
}

double srgbEncode(double linear) {
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

double srgbDecode(double encoded) {
  return encoded <= 0.04045 ? encoded / 12.92 : std::pow((encoded + 0.055) / 1.055, 2.4);
}

// The ordered-dither threshold in [0, 1) at texel (x, y) of `page`: Roberts' R2 sequence
// (fractional parts of multiples of 1/g and 1/g^2, g the plastic number). Along any row,
// column or small window its values are evenly spread, so quantized local means stay within
// about 0.2 LSB of the truth where white noise would stray by 0.5 / sqrt(window). Doubles keep
// the fractional part exact at large coordinates; all channels share the threshold so the
// noise stays grey.
double ditherThreshold(int x, int y, int page) {
  constexpr double kA1 = 0.75487766624669276005;          // 1 / g
  constexpr double kA2 = 0.56984029099805326591;          // 1 / g^2
  constexpr double kPageOffset = 0.61803398874989484820;  // golden ratio: pages differ
  const double t = 0.5 + kA1 * x + kA2 * y + kPageOffset * page;
  return t - std::floor(t);
}

// floor(x * 255 + u) for x in [0, 1], u in [0, 1): the mean over u is x * 255 exactly, 0 maps
// to 0 and 1 to 255, so no clamp biases the ends.
std::uint8_t ditheredByte(double x, double u) {
  return static_cast<std::uint8_t>(std::min(255.0, std::floor(unitInterval(x) * 255.0 + u)));
}

std::uint8_t roundedByte(double x) {
  return static_cast<std::uint8_t>(std::lround(unitInterval(x) * 255.0));
}

// A page whose pixel count disagrees with its size is a caller's bug; better a check failure
// than a read past the end.
void checkSize(const char* who, int width, int height, std::size_t count) {
  LB_CHECK(width > 0 && height > 0 && count == static_cast<std::size_t>(width) * height)
      << fmt::format("{}: {} values for a {} x {} image", who, count, width, height);
}

void appendBytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(context);
  const auto* p = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

}  // namespace

std::vector<std::uint8_t> encodeExrHalf(int width, int height, const std::vector<glm::vec3>& rgb) {
  checkSize("encodeExrHalf", width, height, rgb.size());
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

std::vector<std::uint8_t> encodeRadianceHdr(int width, int height,
                                            const std::vector<glm::vec3>& rgb) {
  checkSize("encodeRadianceHdr", width, height, rgb.size());
  std::vector<float> floats(static_cast<std::size_t>(width) * height * 3);
  for (std::size_t i = 0; i < floats.size(); ++i) {
    const float v = rgb[i / 3][static_cast<int>(i % 3)];
    // RGBE stores neither negatives nor NaN; infinity would overflow the exponent.
    floats[i] = std::isfinite(v) ? std::max(v, 0.0f) : (v > 0 ? 1e30f : 0.0f);
  }
  std::vector<std::uint8_t> bytes;
  if (!stbi_write_hdr_to_func(appendBytes, &bytes, width, height, 3, floats.data()))
    throw Error("encodeRadianceHdr: stb_image_write could not encode the image");
  return bytes;
}

float lightmapScale(const std::vector<const std::vector<glm::vec3>*>& pages) {
  float scale = 0.0f;
  for (const auto* page : pages)
    for (const glm::vec3& v : *page)
      if (std::isfinite(v.r + v.g + v.b)) scale = std::max({scale, v.r, v.g, v.b});
  return scale > 0 ? scale : 1.0f;
}

LightmapEncoding chooseLightmapEncoding(PngEncoding encoding,
                                        const std::vector<const std::vector<glm::vec3>*>& pages) {
  LightmapEncoding e;
  e.encoding = encoding;
  e.scale = lightmapScale(pages);
  if (encoding == PngEncoding::Rgbm) e.scale /= e.rgbmRange;
  return e;
}

float lightmapIntensity(const LightmapEncoding& encoding) {
  return encoding.scale * kPiF;
}

int lightmapChannels(const LightmapEncoding& encoding) {
  return encoding.encoding == PngEncoding::Rgbm ? 4 : 3;
}

std::vector<std::uint8_t> quantizeLightmap(int width, int height, const std::vector<glm::vec3>& rgb,
                                           const LightmapEncoding& encoding, int page) {
  checkSize("quantizeLightmap", width, height, rgb.size());
  const int channels = lightmapChannels(encoding);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(width) * height * channels);
  const double scale = encoding.scale;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      std::uint8_t* out = &bytes[i * channels];
      if (encoding.encoding == PngEncoding::Rgbm) {
        // The smallest M that holds the largest channel, then RGB over M: the RGB bytes use
        // their whole range, which gives the precision stated in encode.h.
        const double range = encoding.rgbmRange;
        double t[3], largest = 0.0;
        for (int c = 0; c < 3; ++c) {
          t[c] = unitInterval(rgb[i][c] / scale / range) * range;
          largest = std::max(largest, t[c]);
        }
        const double m = std::min(255.0, std::ceil(largest / range * 255.0));
        for (int c = 0; c < 3; ++c) out[c] = m > 0 ? roundedByte(t[c] / (m / 255.0 * range)) : 0;
        out[3] = static_cast<std::uint8_t>(m);
        continue;
      }
      const double u = ditherThreshold(x, y, page);
      for (int c = 0; c < 3; ++c) {
        const double linear = unitInterval(rgb[i][c] / scale);
        out[c] =
            ditheredByte(encoding.encoding == PngEncoding::Srgb ? srgbEncode(linear) : linear, u);
      }
    }
  return bytes;
}

std::vector<std::uint8_t> encodeLightmapPng(int width, int height,
                                            const std::vector<glm::vec3>& rgb,
                                            const LightmapEncoding& encoding, int page) {
  const std::vector<std::uint8_t> bytes = quantizeLightmap(width, height, rgb, encoding, page);
  return encodePng(width, height, lightmapChannels(encoding), bytes.data());
}

std::vector<std::uint8_t> encodeLightmapPng(int width, int height,
                                            const std::vector<glm::vec3>& rgb, float scale) {
  LightmapEncoding linear;
  linear.scale = scale;
  return encodeLightmapPng(width, height, rgb, linear, 0);
}

glm::vec3 decodeLightmapTexel(const LightmapEncoding& encoding,
                              const std::array<std::uint8_t, 4>& rgba) {
  glm::vec3 out;
  for (int c = 0; c < 3; ++c) {
    const double code = rgba[static_cast<std::size_t>(c)] / 255.0;
    double t = code;
    if (encoding.encoding == PngEncoding::Srgb) t = srgbDecode(code);
    if (encoding.encoding == PngEncoding::Rgbm) t = code * (rgba[3] / 255.0) * encoding.rgbmRange;
    out[c] = static_cast<float>(t * encoding.scale);
  }
  return out;
}

std::vector<std::uint8_t> encodeUnitGreyPng(int width, int height, const std::vector<float>& values,
                                            int page) {
  checkSize("encodeUnitGreyPng", width, height, values.size());
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      bytes[i] = ditheredByte(values[i], ditherThreshold(x, y, page));
    }
  return encodePng(width, height, 1, bytes.data());
}

std::vector<std::uint8_t> encodeUnitRgbaPng(int width, int height,
                                            const std::vector<glm::vec4>& values, int page) {
  checkSize("encodeUnitRgbaPng", width, height, values.size());
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(width) * height * 4);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      const float threshold = ditherThreshold(x, y, page);
      for (int c = 0; c < 4; ++c) bytes[4 * i + c] = ditheredByte(values[i][c], threshold);
    }
  return encodePng(width, height, 4, bytes.data());
}

std::vector<std::uint8_t> encodeValidityPng(int width, int height,
                                            const std::vector<std::uint8_t>& covered,
                                            const std::vector<std::uint8_t>& valid,
                                            const std::vector<std::uint8_t>& fromBack) {
  std::vector<std::uint8_t> grey(static_cast<std::size_t>(width) * height, 0);
  for (std::size_t i = 0; i < grey.size(); ++i) {
    const bool isCovered = i < covered.size() && covered[i] != 0;
    const bool isValid = i < valid.size() && valid[i] != 0;
    const bool back = i < fromBack.size() && fromBack[i] != 0;
    grey[i] = isValid ? (back ? 224 : 255) : isCovered ? 128 : 0;
  }
  return encodePng(width, height, 1, grey.data());
}

}  // namespace lightbake

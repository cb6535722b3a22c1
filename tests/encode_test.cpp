// Light-map encodings (encode.h): each one decodes back within the precision encode.h states,
// dithering keeps dark gradients from banding, and the bytes depend only on the input.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <stb_image.h>

#include <lightbake/encode.h>
#include <lightbake/error.h>

namespace lightbake::test {
namespace {

// Values 0 .. 4 LSB (of a scale of 1) along a 256-texel line: where rounding bands.
std::vector<double> darkGradient() {
  std::vector<double> lsb(256);
  for (int i = 0; i < 256; ++i) lsb[static_cast<std::size_t>(i)] = 4.0 * i / 255.0;
  return lsb;
}

// The largest distance, over every 16-texel window, between the mean code and the mean of the
// true values (both in LSB).
double worstWindowError(const std::vector<double>& truth, const std::vector<int>& codes) {
  double worst = 0.0;
  for (std::size_t start = 0; start + 16 <= truth.size(); ++start) {
    double t = 0.0, q = 0.0;
    for (std::size_t i = start; i < start + 16; ++i) {
      t += truth[i];
      q += codes[i];
    }
    worst = std::max(worst, std::abs(q - t) / 16.0);
  }
  return worst;
}

LightmapEncoding encodingOf(PngEncoding kind, float scale) {
  LightmapEncoding e;
  e.encoding = kind;
  e.scale = scale;
  return e;
}

std::array<std::uint8_t, 4> texelAt(const std::vector<std::uint8_t>& bytes, std::size_t i,
                                    int channels) {
  std::array<std::uint8_t, 4> rgba{0, 0, 0, 255};
  for (int c = 0; c < channels; ++c)
    rgba[static_cast<std::size_t>(c)] = bytes[i * channels + static_cast<std::size_t>(c)];
  return rgba;
}

// Values over many magnitudes, with unequal channels, below `top`.
std::vector<glm::vec3> spreadValues(float top, std::size_t count) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> exponent(-6.0f, 0.0f), share(0.0f, 1.0f);
  std::vector<glm::vec3> values;
  for (std::size_t i = 0; i < count; ++i) {
    const float magnitude = top * std::pow(10.0f, exponent(rng));
    values.emplace_back(magnitude, magnitude * share(rng), magnitude * share(rng) * share(rng));
  }
  values.emplace_back(top, top, top);
  values.emplace_back(0.0f);
  return values;
}

TEST(Encode, DitherKeepsDarkGradientMeansWhereRoundingBands) {
  const std::vector<double> truth = darkGradient();
  // The gradient along a row and along a column, on two pages: the threshold pattern is
  // even in both directions and for every page offset.
  for (int page = 0; page < 2; ++page)
    for (bool alongRow : {true, false}) {
      const int w = alongRow ? 256 : 3, h = alongRow ? 3 : 256;
      std::vector<glm::vec3> rgb(static_cast<std::size_t>(w) * h);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          rgb[static_cast<std::size_t>(y) * w + x] = glm::vec3(
              static_cast<float>(truth[static_cast<std::size_t>(alongRow ? x : y)] / 255.0));
      const std::vector<std::uint8_t> bytes =
          quantizeLightmap(w, h, rgb, encodingOf(PngEncoding::Linear, 1.0f), page);
      for (int line = 0; line < 3; ++line)
        for (int c = 0; c < 3; ++c) {
          std::vector<int> dithered, rounded;
          for (int i = 0; i < 256; ++i) {
            const std::size_t at = alongRow ? static_cast<std::size_t>(line) * w + i
                                            : static_cast<std::size_t>(i) * w + line;
            dithered.push_back(bytes[3 * at + static_cast<std::size_t>(c)]);
            rounded.push_back(static_cast<int>(std::lround(truth[static_cast<std::size_t>(i)])));
          }
          EXPECT_LE(worstWindowError(truth, dithered), 0.25)
              << "page " << page << (alongRow ? " row " : " column ") << line;
          // The same gradient without dither bands: the test would notice its absence.
          EXPECT_GT(worstWindowError(truth, rounded), 0.25);
        }
    }
}

TEST(Encode, DitherKeepsZeroAndTopAndIsDeterministic) {
  const int w = 64, h = 64;
  for (PngEncoding kind : {PngEncoding::Linear, PngEncoding::Srgb}) {
    const LightmapEncoding e = encodingOf(kind, 2.0f);
    const std::vector<std::uint8_t> zeros =
        quantizeLightmap(w, h, std::vector<glm::vec3>(w * h, glm::vec3(0.0f)), e, 3);
    EXPECT_TRUE(std::all_of(zeros.begin(), zeros.end(), [](std::uint8_t b) { return b == 0; }));
    std::vector<glm::vec3> top(w * h, glm::vec3(2.0f));
    top[0] = glm::vec3(5.0f, std::numeric_limits<float>::infinity(), 2.0f);  // above the scale
    top[1] = glm::vec3(std::numeric_limits<float>::quiet_NaN(), -1.0f, 2.0f);
    const std::vector<std::uint8_t> full = quantizeLightmap(w, h, top, e, 3);
    EXPECT_EQ(full[0], 255);
    EXPECT_EQ(full[1], 255);
    EXPECT_EQ(full[2], 255);
    EXPECT_EQ(full[3], 0) << "NaN becomes 0";
    EXPECT_EQ(full[4], 0) << "negative becomes 0";
    EXPECT_TRUE(std::all_of(full.begin() + 5, full.end(), [](std::uint8_t b) { return b == 255; }));

    std::vector<glm::vec3> grey(w * h, glm::vec3(0.3f, 0.7f, 1.1f));
    const std::vector<std::uint8_t> once = quantizeLightmap(w, h, grey, e, 0);
    EXPECT_EQ(once, quantizeLightmap(w, h, grey, e, 0)) << "same input, same bytes";
    EXPECT_NE(once, quantizeLightmap(w, h, grey, e, 1)) << "pages get their own pattern";
  }
}

// The dither pattern is part of the format: these bytes (worked out from the formula in
// encode.h, in double precision) change only when it does.
TEST(Encode, DitheredBytesMatchTheFormula) {
  const int w = 6, h = 2;
  std::vector<glm::vec3> rgb(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < rgb.size(); ++i)
    for (int c = 0; c < 3; ++c)
      rgb[i][c] = static_cast<float>(
          static_cast<double>(i * 3 + static_cast<std::size_t>(c)) * 0.0137 + 0.001);
  const std::vector<std::uint8_t> expected = {
      0,  3,  7,  11, 15, 18, 21, 25, 28, 32, 35, 39,  42,  45,  49,  53,  57,  60,
      63, 67, 70, 74, 77, 81, 84, 87, 91, 95, 99, 102, 105, 109, 112, 116, 119, 122};
  EXPECT_EQ(quantizeLightmap(w, h, rgb, encodingOf(PngEncoding::Linear, 1.0f), 1), expected);
}

TEST(Encode, LinearAndSrgbRoundTripWithinOneStep) {
  const float scale = 3.5f;
  const std::vector<glm::vec3> values = spreadValues(scale, 2000);
  const int w = static_cast<int>(values.size()), h = 1;
  for (PngEncoding kind : {PngEncoding::Linear, PngEncoding::Srgb}) {
    const LightmapEncoding e = encodingOf(kind, scale);
    const std::vector<std::uint8_t> bytes = quantizeLightmap(w, h, values, e, 0);
    for (std::size_t i = 0; i < values.size(); ++i) {
      const glm::vec3 back = decodeLightmapTexel(e, texelAt(bytes, i, 3));
      for (int c = 0; c < 3; ++c) {
        const float v = values[i][c];
        // Dithered floor: below one step of the code. In sRGB a step in linear terms is at most
        // the curve's steepest slope (2.28, at the top) over 255, and 1 / (12 x 255) in the
        // toe below 0.0031308 (a step up from the toe's top reaches the curve, slope 1 / 12.7).
        const float step = kind == PngEncoding::Linear ? 1.0f / 255.0f
                           : v / scale <= 0.0031308f   ? 1.0f / (12.0f * 255.0f)
                                                       : 2.28f / 255.0f;
        EXPECT_LE(std::abs(back[c] - v), step * scale * 1.0001f)
            << pngEncodingName(kind) << " texel " << i << " channel " << c;
      }
    }
  }
}

TEST(Encode, RgbmRoundTripsWithinItsStatedPrecision) {
  std::vector<glm::vec3> values = spreadValues(40.0f, 4000);
  const LightmapEncoding e = chooseLightmapEncoding(PngEncoding::Rgbm, {&values});
  EXPECT_FLOAT_EQ(e.scale, 40.0f / kRgbmRange);
  EXPECT_FLOAT_EQ(lightmapIntensity(e), e.scale * 3.14159265f);
  const int w = static_cast<int>(values.size()), h = 1;
  const std::vector<std::uint8_t> bytes = quantizeLightmap(w, h, values, e, 0);
  ASSERT_EQ(lightmapChannels(e), 4);
  for (std::size_t i = 0; i < values.size(); ++i) {
    const glm::vec3 back = decodeLightmapTexel(e, texelAt(bytes, i, 4));
    const float largest = std::max({values[i].r, values[i].g, values[i].b}) / e.scale;
    // encode.h: within 1/255 of the largest channel (in t) from rgbmRange / 255 up, within
    // rgbmRange / (2 x 255^2) below.
    const float bound =
        largest >= kRgbmRange / 255.0f ? largest / 255.0f : kRgbmRange / (2.0f * 255.0f * 255.0f);
    for (int c = 0; c < 3; ++c)
      EXPECT_LE(std::abs(back[c] - values[i][c]) / e.scale, bound * 1.0001f)
          << "texel " << i << " channel " << c << " largest " << largest;
  }
  EXPECT_EQ(bytes[4 * (values.size() - 2) + 3], 255) << "the brightest texel uses all of M";
  EXPECT_EQ(decodeLightmapTexel(e, texelAt(bytes, values.size() - 1, 4)), glm::vec3(0.0f));
}

TEST(Encode, PngsDecodeToTheQuantizedBytes) {
  std::vector<glm::vec3> values = spreadValues(2.0f, 300);
  values.resize(20 * 15, glm::vec3(0.5f));
  for (PngEncoding kind : {PngEncoding::Linear, PngEncoding::Srgb, PngEncoding::Rgbm}) {
    const LightmapEncoding e = chooseLightmapEncoding(kind, {&values});
    const std::vector<std::uint8_t> png = encodeLightmapPng(20, 15, values, e, 2);
    int w = 0, h = 0, channels = 0;
    stbi_uc* pixels =
        stbi_load_from_memory(png.data(), static_cast<int>(png.size()), &w, &h, &channels, 0);
    ASSERT_NE(pixels, nullptr) << pngEncodingName(kind);
    EXPECT_EQ(w, 20);
    EXPECT_EQ(h, 15);
    EXPECT_EQ(channels, lightmapChannels(e));
    const std::vector<std::uint8_t> decoded(pixels, pixels + w * h * channels);
    stbi_image_free(pixels);
    EXPECT_EQ(decoded, quantizeLightmap(20, 15, values, e, 2)) << pngEncodingName(kind);
  }
}

TEST(Encode, AmbientOcclusionPngIsLinearGreyKeepingZeroAndOne) {
  std::vector<float> ao(32 * 8);
  for (std::size_t i = 0; i < ao.size(); ++i) ao[i] = static_cast<float>(i % 32) / 31.0f;
  const std::vector<std::uint8_t> png = encodeUnitGreyPng(32, 8, ao, 0);
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels =
      stbi_load_from_memory(png.data(), static_cast<int>(png.size()), &w, &h, &channels, 0);
  ASSERT_NE(pixels, nullptr);
  ASSERT_EQ(channels, 1);
  for (std::size_t i = 0; i < ao.size(); ++i) {
    EXPECT_LT(std::abs(pixels[i] / 255.0f - ao[i]), 1.0f / 255.0f) << i;
    if (ao[i] == 0.0f) {
      EXPECT_EQ(pixels[i], 0);
    }
    if (ao[i] == 1.0f) {
      EXPECT_EQ(pixels[i], 255);
    }
  }
  stbi_image_free(pixels);
}

// Radiance .hdr: stb_image reads it back to RGBE precision, 1% of the texel's largest channel.
TEST(Encode, RadianceHdrRoundTripsWithinRgbePrecision) {
  std::vector<glm::vec3> values = spreadValues(1000.0f, 200);
  values.resize(16 * 13, glm::vec3(0.25f, 0.5f, 0.125f));
  values[5] = glm::vec3(-1.0f, std::numeric_limits<float>::quiet_NaN(), 2.0f);
  const std::vector<std::uint8_t> bytes = encodeRadianceHdr(16, 13, values);
  int w = 0, h = 0, channels = 0;
  float* back =
      stbi_loadf_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &channels, 3);
  ASSERT_NE(back, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, 16);
  EXPECT_EQ(h, 13);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i == 5) continue;
    const float largest = std::max({values[i].r, values[i].g, values[i].b});
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(back[3 * i + c], values[i][c], 0.01f * largest + 1e-30f)
          << "texel " << i << " channel " << c;
  }
  EXPECT_EQ(back[15], 0.0f) << "negative becomes 0";
  EXPECT_EQ(back[16], 0.0f) << "NaN becomes 0";
  EXPECT_NEAR(back[17], 2.0f, 0.02f);
  stbi_image_free(back);
}

// A value count that disagrees with the size is the caller's bug: a check, not an input error.
TEST(Encode, ValueCountMustMatchTheSize) {
  const std::vector<glm::vec3> three(3);
  EXPECT_THROW(quantizeLightmap(2, 2, three, LightmapEncoding{}, 0), CheckFailure);
  EXPECT_THROW(encodeRadianceHdr(2, 2, three), CheckFailure);
  EXPECT_THROW(encodeExrHalf(2, 2, three), CheckFailure);
  EXPECT_THROW(encodeUnitGreyPng(2, 2, std::vector<float>(5), 0), CheckFailure);
}

TEST(Encode, EncodingNamesParse) {
  for (PngEncoding kind : {PngEncoding::Linear, PngEncoding::Srgb, PngEncoding::Rgbm}) {
    PngEncoding parsed = PngEncoding::Linear;
    EXPECT_TRUE(parsePngEncoding(pngEncodingName(kind), parsed));
    EXPECT_EQ(parsed, kind);
  }
  PngEncoding untouched = PngEncoding::Srgb;
  EXPECT_FALSE(parsePngEncoding("bogus", untouched));
  EXPECT_EQ(untouched, PngEncoding::Srgb);
}

}  // namespace
}  // namespace lightbake::test

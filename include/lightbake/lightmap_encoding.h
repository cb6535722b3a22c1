// How an 8-bit light-map PNG stores E/pi (irradiance over pi): the description a material's
// light map carries (Material::lightmapEncoding, extras.lightbake in the file), apart from the
// encoders (encode.h), so that the scene model needs nothing of export.
//
// Every encoding decodes a texel to t (below) and E/pi = t x scale, so MOZ_lightmap's
// intensity = scale x pi makes t x intensity the irradiance E that a three.js-style reader
// multiplies by albedo / pi:
//   linear: t = c / 255                                  (RGB PNG, scale = largest value)
//   srgb:   t = sRGB-decode(c / 255)                     (RGB PNG, scale = largest value), the
//           IEC 61966-2-1 curve, for engines that sample the texture as sRGB
//   rgbm:   t = (c_rgb / 255) x (a / 255) x rgbmRange    (RGBA PNG, linear space, range 16 as
//           three.js's RGBM16; scale = largest value / rgbmRange, so the brightest texel has
//           M = 255). The texture is read as data (no sRGB decode, no premultiplied alpha);
//           a reader filters the codes and decodes after, as three.js's RGBM16 did.
// rgbm is lightbake's default (BakeOutputOptions, `--png-encoding`): decoded back it is within
// 0.24% of the float map at the 95th percentile over lit texels, sRGB 2.1%, linear 9.4%
// (bench/png_encodings_bench.cpp, README "Light-map encodings").
#pragma once

#include <string>

namespace lightbake {

enum class PngEncoding { Linear, Srgb, Rgbm };

constexpr float kRgbmRange = 16.0f;

struct LightmapEncoding {
  PngEncoding encoding = PngEncoding::Linear;
  float scale = 1.0f;            // E/pi = t x scale
  float rgbmRange = kRgbmRange;  // rgbm only
};

// "linear", "srgb", "rgbm": the names used on the command line, in report.json and in
// extras.lightbake.lightmapEncoding.
inline const char* pngEncodingName(PngEncoding encoding) {
  switch (encoding) {
    case PngEncoding::Srgb:
      return "srgb";
    case PngEncoding::Rgbm:
      return "rgbm";
    case PngEncoding::Linear:
      break;
  }
  return "linear";
}

// False, leaving `out` as it was, when `name` is none of them.
inline bool parsePngEncoding(const std::string& name, PngEncoding& out) {
  for (PngEncoding e : {PngEncoding::Linear, PngEncoding::Srgb, PngEncoding::Rgbm})
    if (name == pngEncodingName(e)) {
      out = e;
      return true;
    }
  return false;
}

}  // namespace lightbake

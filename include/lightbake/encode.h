// Light-map encodings, used only at export: the bake keeps linear float E/pi (irradiance over
// pi), and each file format stores it as stated here so that a reader can get it back.
//
// Contract: images are `width` x `height` values (each at least 1), row-major, rows top to
// bottom; another value count is a caller's bug and throws CheckFailure (error.h), except that
// encodeValidityPng reads a missing mask value as 0. Every function returns the file's bytes and
// depends only on its arguments (no clock, no thread count).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/lightmap_encoding.h>

namespace lightbake {

// Linear half-float RGBA OpenEXR bytes (alpha 1), rows top to bottom: E/pi as it is.
std::vector<std::uint8_t> encodeExrHalf(int width, int height, const std::vector<glm::vec3>& rgb);

// Radiance .hdr (RGBE, run-length encoded) bytes, rows top to bottom: E/pi as it is, to RGBE
// precision (8-bit mantissa per channel over a shared exponent: about 1% of the largest channel).
std::vector<std::uint8_t> encodeRadianceHdr(int width, int height,
                                            const std::vector<glm::vec3>& rgb);

// ---------------------------------------------------------------------------------------------
// 8-bit PNG light maps for viewers that read MOZ_lightmap, in the encodings that
// lightmap_encoding.h defines (PngEncoding, LightmapEncoding: what a texel decodes to).
//
// Precision of rgbm: each channel within 1/255 of the texel's largest channel when that is at
// least rgbmRange / 255 (in t); below it, within rgbmRange / 255^2 / 2. linear and srgb are
// dithered before quantization (see quantizeLightmap); rgbm is not: its steps shrink with the
// value, so dark gradients do not band.

// The largest finite channel over all pages (1 when there is none above zero), so one scale
// and one intensity serve every page.
float lightmapScale(const std::vector<const std::vector<glm::vec3>*>& pages);
// The encoding of `encoding` for these pages: its scale so that the largest value fits.
LightmapEncoding chooseLightmapEncoding(PngEncoding encoding,
                                        const std::vector<const std::vector<glm::vec3>*>& pages);
// MOZ_lightmap's intensity: scale x pi.
float lightmapIntensity(const LightmapEncoding& encoding);

// 3 for linear and srgb (RGB), 4 for rgbm (RGBA).
int lightmapChannels(const LightmapEncoding& encoding);

// The 8-bit texels of one page, rows top to bottom, lightmapChannels() bytes each. Dither
// (linear, srgb): each channel c = floor(x x 255 + u) for the encoded x in [0, 1], where u in
// [0, 1) is an ordered threshold from the R2 low-discrepancy sequence over (x, y), offset per
// `page`: the mean over any small window equals the true value (no banding), zero stays 0 and
// 1 stays 255 without clamping, and the bytes depend only on the input.
std::vector<std::uint8_t> quantizeLightmap(int width, int height, const std::vector<glm::vec3>& rgb,
                                           const LightmapEncoding& encoding, int page);
// quantizeLightmap as PNG bytes.
std::vector<std::uint8_t> encodeLightmapPng(int width, int height,
                                            const std::vector<glm::vec3>& rgb,
                                            const LightmapEncoding& encoding, int page);
// Linear, page 0.
std::vector<std::uint8_t> encodeLightmapPng(int width, int height,
                                            const std::vector<glm::vec3>& rgb, float scale);

// One texel back to E/pi = t x scale (so E = t x intensity), for a renderer reading the PNG.
// For linear and srgb alpha is ignored. The encoding of a material's light map is in its
// extras.lightbake (io.h, ExportOptions); without them (another tool, an older lightbake) take
// linear with scale = MOZ_lightmap intensity / pi.
glm::vec3 decodeLightmapTexel(const LightmapEncoding& encoding,
                              const std::array<std::uint8_t, 4>& rgba);

// A single-channel 8-bit PNG of values in [0, 1] (ambient occlusion), linear and dithered as
// quantizeLightmap's linear encoding with scale 1.
std::vector<std::uint8_t> encodeUnitGreyPng(int width, int height, const std::vector<float>& values,
                                            int page);

// An RGBA 8-bit PNG of four values in [0, 1] per texel (LightmapPage::shadowMask), linear and
// dithered as encodeUnitGreyPng: c = 255 v.
std::vector<std::uint8_t> encodeUnitRgbaPng(int width, int height,
                                            const std::vector<glm::vec4>& values, int page);

// A one-channel PNG of a page's validity (LightmapPage::valid and ::covered): 255 where valid,
// 224 where valid and baked for the back of a double-sided surface (`fromBack`, per texel; empty:
// none; a reader that knows only "192 and up is valid" reads it as valid), 128 where covered but
// invalid (the sample lies inside geometry), 0 where no triangle touches.
std::vector<std::uint8_t> encodeValidityPng(int width, int height,
                                            const std::vector<std::uint8_t>& covered,
                                            const std::vector<std::uint8_t>& valid,
                                            const std::vector<std::uint8_t>& fromBack = {});

}  // namespace lightbake

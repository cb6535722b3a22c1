// Light-map encodings, used only at export: the bake keeps linear float.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace lightbake {

// Linear half-float RGBA OpenEXR bytes (alpha 1), rows top to bottom.
std::vector<std::uint8_t> encodeExrHalf(int width, int height, const std::vector<glm::vec3>& rgb);

// An 8-bit PNG for viewers that read MOZ_lightmap: texel = value / scale (linear, clamped), and
// the extension's intensity = scale x pi, so that texel x intensity is the irradiance E that a
// three.js-style reader multiplies by albedo / pi. `scale` is the largest value over all pages,
// so one intensity serves every page.
float lightmapScale(const std::vector<const std::vector<glm::vec3>*>& pages);
std::vector<std::uint8_t> encodeLightmapPng(int width, int height,
                                            const std::vector<glm::vec3>& rgb, float scale);

// A one-channel PNG of a page's validity (LightmapPage::valid and ::covered): 255 where valid,
// 128 where covered but invalid (the sample lies inside geometry), 0 where no triangle touches.
std::vector<std::uint8_t> encodeValidityPng(int width, int height,
                                            const std::vector<std::uint8_t>& covered,
                                            const std::vector<std::uint8_t>& valid);

}  // namespace lightbake

// Rendered images out: the tone curve, PNG and EXR bytes.
#include <algorithm>
#include <cmath>

#include <lightbake/encode.h>
#include <lightbake/render.h>

#include "core/image.h"
#include "core/texture.h"

namespace lightbake {

// Both curves follow three.js r187's src/renderers/shaders/ShaderChunk/
// tonemapping_pars_fragment.glsl.js line by line (its constants, its order of operations), in
// float as the GPU computes them; exposure is applied by the caller (three: toneMappingExposure).
glm::vec3 toneMapAces(const glm::vec3& radiance) {
  // sRGB => XYZ => D65_2_D60 => AP1 => RRT_SAT, and back: three's matrices, given there by
  // columns (glm's constructor takes columns too).
  const glm::mat3 input(glm::vec3(0.59719f, 0.07600f, 0.02840f),
                        glm::vec3(0.35458f, 0.90834f, 0.13383f),
                        glm::vec3(0.04823f, 0.01566f, 0.83777f));
  const glm::mat3 output(glm::vec3(1.60475f, -0.10208f, -0.00327f),
                         glm::vec3(-0.53108f, 1.10813f, -0.07276f),
                         glm::vec3(-0.07367f, -0.00605f, 1.07602f));
  glm::vec3 v = input * (radiance / 0.6f);
  const glm::vec3 a = v * (v + 0.0245786f) - 0.000090537f;
  const glm::vec3 b = v * (0.983729f * v + 0.4329510f) + 0.238081f;
  v = output * (a / b);
  return glm::clamp(v, glm::vec3(0.0f), glm::vec3(1.0f));
}

glm::vec3 toneMapNeutral(const glm::vec3& radiance) {
  constexpr float kStartCompression = 0.8f - 0.04f, kDesaturation = 0.15f;
  glm::vec3 colour = radiance;
  const float x = std::min({colour.r, colour.g, colour.b});
  const float offset = x < 0.08f ? x - 6.25f * x * x : 0.04f;
  colour -= offset;
  const float peak = std::max({colour.r, colour.g, colour.b});
  if (peak >= kStartCompression) {
    const float d = 1.0f - kStartCompression;
    const float newPeak = 1.0f - d * d / (peak + d - kStartCompression);
    colour *= newPeak / peak;
    const float g = 1.0f - 1.0f / (kDesaturation * (peak - newPeak) + 1.0f);
    colour = glm::mix(colour, glm::vec3(newPeak), g);
  }
  // three leaves the clamp to the 8-bit framebuffer.
  return glm::clamp(colour, glm::vec3(0.0f), glm::vec3(1.0f));
}

glm::vec3 toneMap(const glm::vec3& radiance, ToneCurve curve) {
  return curve == ToneCurve::Neutral ? toneMapNeutral(radiance) : toneMapAces(radiance);
}

const char* toneCurveName(ToneCurve curve) {
  return curve == ToneCurve::Neutral ? "neutral" : "aces";
}

bool parseToneCurve(const std::string& name, ToneCurve& out) {
  for (ToneCurve c : {ToneCurve::Aces, ToneCurve::Neutral})
    if (name == toneCurveName(c)) {
      out = c;
      return true;
    }
  return false;
}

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

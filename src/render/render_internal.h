// Between the rasterizer (render.cpp), the views it shades (shade.cpp) and the reference path
// tracer (reference.cpp), which draws the same view by other means.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/render.h>

namespace lightbake::renderer {

// What one sample of the image sees: a triangle and the perspective-correct barycentric
// coordinates of its corners 1 and 2 (corner 0 has the rest).
struct SampleHit {
  std::int32_t triangle = -1;
  float b1 = 0.0f, b2 = 0.0f;
};

// How the barycentric coordinates of a visible point change from one sample to the next, along x
// and along y of the sample grid: the footprint that picks a texture's mip level.
struct Footprint {
  glm::vec3 dx{0.0f}, dy{0.0f};
};

// The colour of a surface point under one view. Built once per render; read from many threads.
class Shader {
 public:
  // Throws Error when the scene has nothing to show for the view; adds warnings otherwise.
  Shader(const Scene& scene, const RenderOptions& options, std::vector<std::string>& warnings);

  // False where alpha MASK cuts the point out.
  bool keeps(std::uint32_t triangle, const glm::vec3& bary) const;
  // Base-colour alpha of a BLEND material's point (1 for the others).
  float opacity(std::uint32_t triangle, const glm::vec3& bary) const;
  // The linear value of a visible point (radiance for lit views).
  glm::vec3 shade(std::uint32_t triangle, const glm::vec3& bary, const Footprint& footprint) const;
  // Linear value to display value: exposure (a factor) and tone curve for lit views, a clamp
  // otherwise.
  glm::vec3 display(const glm::vec3& linear, float exposureScale) const;
  bool toneMapped() const { return view_ == RenderView::Lit || view_ == RenderView::Lightmap; }

 private:
  glm::vec2 uv0(std::uint32_t triangle, const glm::vec3& bary) const;
  glm::vec2 uv1(std::uint32_t triangle, const glm::vec3& bary) const;
  // UV and its change per sample along x and y, at TEXCOORD_0.
  struct TexturePoint {
    glm::vec2 uv, dx{0.0f}, dy{0.0f};
  };
  TexturePoint uv0(std::uint32_t triangle, const glm::vec3& bary, const Footprint& f) const;
  // A colour texture, trilinearly from its mip levels (level 0 alone for a zero footprint).
  glm::vec4 sampleColour(const TextureRef& ref, const TexturePoint& at) const;
  glm::vec4 baseColor(const Material& m, const TexturePoint& at) const;
  glm::vec3 emission(const Material& m, const TexturePoint& at) const;
  // E / pi from the material's light map; `has` says whether it has one to read.
  glm::vec3 lightmapOverPi(const Material& m, glm::vec2 uv, bool& has) const;
  // With a directional light map (Material::directionalTexture): what the light map's E/pi is
  // multiplied by for the material's normal map at the point (directional.h); 1 without.
  float directionalFactor(const Material& m, std::uint32_t triangle, const glm::vec3& bary,
                          const TexturePoint& at, glm::vec2 lightmapUv) const;
  // The material's normal-mapped unit normal at the point (the interpolated vertex normal
  // `surface` without a normal map), in a tangent frame from the triangle's TEXCOORD_0.
  glm::vec3 mappedNormal(const Material& m, std::uint32_t triangle, const glm::vec3& surface,
                         const TexturePoint& at) const;
  // E/pi of the mixed lights (Light::shadowMaskChannel) at the point, each unshadowed
  // (Lambert, the bake's units: punctualIrradianceOverPi) times its channel of the material's
  // shadowMaskTexture; 0 without a mask or such a light.
  glm::vec3 mixedLightOverPi(const Material& m, std::uint32_t triangle, const glm::vec3& bary,
                             glm::vec2 lightmapUv) const;
  glm::vec3 chartColour(std::uint32_t triangle, glm::vec2 uv) const;
  glm::vec3 validityColour(const Material& m, glm::vec2 uv) const;

  const Scene& scene_;
  RenderView view_;
  float exposureScale_;  // RenderOptions::exposure, for the validity view's grey shading
  ToneCurve tone_;
  bool lightmapsReadable_;              // the scene has TEXCOORD_1 for its light maps
  std::vector<std::uint32_t> chartOf_;  // per triangle, for the charts view
  struct DecodedLightmap {
    int width = 0, height = 0;
    std::vector<glm::vec3> overPi;  // E/pi per texel
  };
  std::vector<DecodedLightmap> decodedLightmaps_;
  std::vector<std::int32_t> decodedLightmapOf_;  // per material; -1: no light map to read
  // Per scene image used as a colour texture: its mip levels after the image itself.
  std::vector<std::vector<Image>> mipLevels_;
  std::vector<const Light*> mixedLights_;  // lights with a shadow-mask channel
};

// The options render() draws with: the height from the camera's aspect ratio where it is 0;
// OptionsError for sizes, supersampling and exposure out of range.
RenderOptions checkedRenderOptions(const Scene& scene, const RenderOptions& requested);

// The camera the options ask for, checked (Error for an unknown name or an unusable camera);
// sets result.camera and result.cameraDescription, and warns of an aspect ratio unlike the
// image's.
void chooseRenderCamera(const Scene& scene, const RenderOptions& options, RenderResult& result);

// World-space rays through positions of a gridWidth x gridHeight sample grid (x right, y down,
// sample i's centre at i + 0.5), as the rasterizer projects: from the eye (or the view plane,
// orthographic) through the point, starting at the near plane.
class CameraRays {
 public:
  CameraRays(const Camera& camera, int gridWidth, int gridHeight);
  // The ray through (gx, gy): `direction` unit, the near plane at distance tNear.
  void at(double gx, double gy, glm::vec3& origin, glm::vec3& direction, float& tNear) const;

 private:
  glm::mat4 worldFromView_;
  bool perspective_;
  double scaleX_, scaleY_, width_, height_;
  float znear_;
};

// The exposure (stops) that shows the log-average luminance of the covered samples as mid grey.
float autoExposure(const std::vector<glm::vec3>& values, const std::vector<std::uint8_t>& covered,
                   int width, int height);

// result.linear, display and coverage from the samples' values: a box filter over each pixel's
// ss x ss samples (RenderOptions::supersample), the display value the shader's tone curve of
// each sample at `exposureScale`, averaged.
void resolveSamples(const std::vector<glm::vec3>& values, const std::vector<std::uint8_t>& covered,
                    int ss, const Shader& shader, float exposureScale, RenderResult& result);

}  // namespace lightbake::renderer

// A software rasterizer that draws a baked scene as a real-time engine would: the light map
// (bilinear, at TEXCOORD_1) times the base colour (baseColorTexture at TEXCOORD_0 x
// baseColorFactor, sRGB-decoded), plus emission. Z-buffered, perspective-correct, back faces of
// single-sided materials culled, alpha MASK cut out, alpha BLEND composited per sample from far to
// near, supersampled and box-filtered.
//
// Output values: `linear` is radiance (W/(sr m^2)-like glTF units) for the lit view; `display`
// is what a screen shows before the sRGB transfer function: for the lit and light-map views
// the tone curve of each sample (exposure, then RenderOptions::tone: three.js's ACES filmic or
// Khronos PBR Neutral curve) averaged over the pixel, so that bright edges anti-alias as they do
// on a GPU that resolves after tone mapping; for the other views the colours themselves.
//
// Colour textures are read trilinearly from mip levels (2 x 2 box averages in linear light), the
// level picked per sample from the footprint of the next samples on the surface's plane; the
// alpha MASK test reads the full-size level. Light maps are read bilinearly, without mips, as
// their sampler asks. A camera's zfar is ignored.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

namespace lightbake {

enum class RenderView {
  Lit,       // albedo x light map + emission
  Lightmap,  // the light map alone (albedo 1, no emission)
  Albedo,    // base colour
  Charts,    // each light-map chart in its own colour over the light-map texel grid
  Validity,  // the bake's validity mask: valid grey, invalid red, uncovered blue
};

// The tone curves, each exactly as three.js r187 computes it (tonemapping_pars_fragment), so that
// `lightbake render` and a three.js page (`lightbake view`) with the same exposure and curve show
// the same picture.
enum class ToneCurve {
  Aces,     // ACESFilmicToneMapping: x / 0.6, sRGB -> AP1, the RRT + ODT fit, AP1 -> sRGB
  Neutral,  // NeutralToneMapping: Khronos PBR Neutral (linear below 0.76, hue-keeping above)
};

struct RenderOptions {
  // Pixels; height 0: from the glTF camera's aspect ratio, or 4:3 when it has none.
  int width = 1024, height = 768;
  RenderView view = RenderView::Lit;
  // The glTF camera of this name; empty: the file's first camera, or an automatic one framing
  // the scene's bounds when the file has none.
  std::string camera;
  bool autoCamera = false;  // the automatic camera even when the file has cameras
  int supersample = 2;      // samples per pixel along each axis, box-filtered
  float exposure = 0.0f;    // stops: lit and light-map values x 2^exposure before the tone curve
  // Instead of `exposure`: the one that shows the log-average luminance of the lit samples as
  // mid grey (0.18), as a camera's auto exposure would.
  bool autoExposure = false;
  ToneCurve tone = ToneCurve::Aces;  // lit and light-map views
  int threads = 0;                   // 0: all cores; the image is the same for any count
};

struct RenderResult {
  int width = 0, height = 0;
  std::vector<glm::vec3> linear;   // per pixel, the mean of its samples; rows top to bottom
  std::vector<glm::vec3> display;  // per pixel, display-referred in [0,1], before sRGB encoding
  std::vector<float> coverage;     // per pixel, the share of its samples that hit a surface
  float exposure = 0.0f;           // the exposure used (stops)
  Camera camera;                   // the camera drawn from
  std::string cameraDescription;   // which camera, for a log line
  std::vector<std::string> warnings;
};

// Draws `scene` (with its light maps, for the lit and light-map views). Throws Error for an
// unknown camera name (listing the names there are), a view the file has nothing for (no light
// map for `lightmap`, no TEXCOORD_1 for `charts`, no validity mask for `validity`) and bad
// sizes. The lit view of a scene without light maps shows albedo + emission, with a warning.
// Deterministic: the same bytes for any thread count.
RenderResult render(const Scene& scene, const RenderOptions& options = {});

// The automatic camera: looking at the centre of the scene's bounds from above and to the
// front right (+X, +Y, +Z), far enough that the bounding sphere fits the view at `aspect`
// (width / height).
Camera frameSceneCamera(const Scene& scene, float aspect);

// Where `world` lands in a width x height image seen through `camera` (with the image's
// aspect): x right and y down in pixels, z the distance in front of the camera (negative:
// behind it).
glm::vec3 projectToImage(const Camera& camera, int width, int height, const glm::vec3& world);

// The tone curves, on exposed radiance (radiance x 2^exposure), clamped to [0,1]. ACES is
// three.js's ACESFilmicToneMapping (Hill's fit of the ACES RRT + ODT for sRGB, after three's
// 1/0.6 brightening); Neutral is three.js's NeutralToneMapping (Khronos PBR Neutral).
glm::vec3 toneMapAces(const glm::vec3& radiance);
glm::vec3 toneMapNeutral(const glm::vec3& radiance);
glm::vec3 toneMap(const glm::vec3& radiance, ToneCurve curve);
// "aces", "neutral": the names used on the command line and in the viewer's URL.
const char* toneCurveName(ToneCurve curve);
// False, leaving `out` as it was, when `name` is neither.
bool parseToneCurve(const std::string& name, ToneCurve& out);

// 8-bit sRGB PNG of `display`; half-float OpenEXR of `linear` (encode.h's encodeExrHalf).
std::vector<std::uint8_t> encodeRenderPng(const RenderResult& image);
std::vector<std::uint8_t> encodeRenderExr(const RenderResult& image);

}  // namespace lightbake

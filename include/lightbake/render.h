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
//
// renderReference draws the same view without the light map: a path tracer (docs/ALGORITHMS.md,
// "The reference path tracer"), the ground truth that the light map approximates.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/bake.h>
#include <lightbake/probes.h>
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

// What the reference path tracer takes beside the view's RenderOptions.
struct ReferenceOptions {
  // Paths per pixel, rounded up to a multiple of RenderOptions::supersample^2: each of a pixel's
  // supersample x supersample samples of the rasterizer becomes a square stratum of the pixel
  // with as many jittered paths (see referenceSamplesPerPixel).
  int samples = 256;
  // Where a stratum's camera rays go: false, through its centre, the very point render() shades
  // for that sample, so that a comparison with render() measures the light alone (edges and
  // textures sampled alike); true, jittered uniformly over the stratum, which integrates the
  // pixel's box filter over its area (anti-aliased edges, textures averaged over the pixel).
  bool jitter = false;
  // The light as bake() with these options gives it: bounces, skyRadiance / skyMap / skyMapScale,
  // lightRadiusOverride, sunAngleOverrideDegrees and seed. Its other fields are not used (the
  // threads are RenderOptions::threads).
  BakeOptions lighting;
};

// The paths per pixel renderReference takes: samples rounded up to a multiple of supersample^2.
int referenceSamplesPerPixel(const RenderOptions& options, const ReferenceOptions& reference);

// The lit view of render() path-traced, no light map read: at the same camera, size and sample
// grid, each visible point's radiance is albedo x E/pi + emission, E its irradiance from the
// scene's lights, emissive surfaces and reference.lighting's sky over diffuse bounces (until
// Russian roulette ends the path by default, at most lighting.bounces), estimated as bake()
// estimates a texel's (the same integrator), but at the point the camera sees. Back faces of
// single-sided materials are skipped, alpha MASK cuts out and BLEND composites as in render(); the
// background is black. `linear`, `display` (the tone curve of each stratum's mean, averaged) and
// `coverage` mean what they mean for render(). Throws what render() throws, and OptionsError for a
// view other than Lit, samples under 1 or lighting options that bake() refuses. Deterministic: each
// pixel draws from random streams of its own (seed, pixel, sample), so the bytes are the same for
// any thread count.
RenderResult renderReference(const Scene& scene, const RenderOptions& options,
                             const ReferenceOptions& reference);

// The automatic camera: looking at the centre of the scene's bounds from above and to the
// front right (+X, +Y, +Z), far enough that the bounding sphere fits the view at `aspect`
// (width / height).
Camera frameSceneCamera(const Scene& scene, float aspect);

// Where `world` lands in a width x height image seen through `camera` (with the image's
// aspect): x right and y down in pixels, z the distance in front of the camera (negative:
// behind it).
glm::vec3 projectToImage(const Camera& camera, int width, int height, const glm::vec3& world);

// `render --probe-test`: draws over `image` a sphere of `radius` (metres) at each point, lit by
// the light probes interpolated there (interpolateProbes, probes.h): per pixel, albedo x E/pi for
// the sphere's normal (shIrradianceOverPi), exposed and tone-mapped as the image was with `tone`.
// The spheres are drawn on top (no depth test against the scene), nearest last; their outline is
// the projected disc of radius the projected `radius` (exact for an orthographic camera, a close
// approximation for a perspective one away from the image's edges).
void drawProbeSpheres(RenderResult& image, const ProbeSet& probes,
                      const std::vector<glm::vec3>& points, float radius, float albedo,
                      ToneCurve tone);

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

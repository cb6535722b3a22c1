// The views: what colour a visible surface point gets.
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <lightbake/bake.h>
#include <lightbake/directional.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>

#include "core/math.h"
#include "core/texture.h"
#include "geometry/uv_islands.h"
#include "render/render_internal.h"

namespace lightbake {

namespace renderer {
namespace {

bool hasTexture(const Scene& scene, const TextureRef& ref) {
  return ref.image >= 0 && static_cast<std::size_t>(ref.image) < scene.images.size() &&
         scene.images[static_cast<std::size_t>(ref.image)].width > 0;
}

// Validity mask levels (encodeValidityPng: 255 valid, 224 valid and baked for the back, 128
// covered but inside geometry, 0 uncovered), read halfway between.
constexpr int kValidityValidAbove = 192, kValidityFrontAbove = 240, kValidityCoveredAbove = 64;

// Chart k's colour: hues a golden-ratio turn apart, so that charts numbered one after the other
// (neighbours, mostly) never look alike; saturation and value alternate for a second cue.
glm::vec3 colourOfChart(std::uint32_t k) {
  const float hue = std::fmod(static_cast<float>(k) * 0.6180339887f, 1.0f) * 6.0f;
  const float saturation = (k % 2 == 0) ? 0.55f : 0.8f;
  const float value = (k % 3 == 0) ? 0.8f : 0.95f;
  const glm::vec3 rgb = glm::clamp(
      glm::abs(glm::mod(hue + glm::vec3(0.0f, 4.0f, 2.0f), 6.0f) - 3.0f) - 1.0f, 0.0f, 1.0f);
  return value * glm::mix(glm::vec3(1.0f), rgb, saturation);
}

// The mip levels below `image`, each half the size of the one above (rounded down, at least 1)
// and its 2 x 2 box average in linear light, stored sRGB-encoded again like the image.
std::vector<Image> buildMipLevels(const Image& image) {
  std::vector<Image> levels;
  const Image* above = &image;
  while (above->width > 1 || above->height > 1) {
    Image level;
    level.name = image.name;
    level.width = std::max(1, above->width / 2);
    level.height = std::max(1, above->height / 2);
    level.rgba.resize(static_cast<std::size_t>(level.width) * level.height * 4);
    for (int y = 0; y < level.height; ++y)
      for (int x = 0; x < level.width; ++x) {
        glm::vec4 sum(0.0f);
        for (int k = 0; k < 4; ++k) {
          const int sx = std::min(2 * x + (k & 1), above->width - 1);
          const int sy = std::min(2 * y + (k >> 1), above->height - 1);
          const std::uint8_t* p =
              &above->rgba[(static_cast<std::size_t>(sy) * above->width + sx) * 4];
          sum += glm::vec4(srgbToLinear(p[0] / 255.0f), srgbToLinear(p[1] / 255.0f),
                           srgbToLinear(p[2] / 255.0f), p[3] / 255.0f);
        }
        const glm::vec4 mean = sum * 0.25f;
        std::uint8_t* out = &level.rgba[(static_cast<std::size_t>(y) * level.width + x) * 4];
        for (int c = 0; c < 3; ++c)
          out[c] = static_cast<std::uint8_t>(std::lround(linearToSrgb(mean[c]) * 255.0f));
        out[3] = static_cast<std::uint8_t>(std::lround(mean.a * 255.0f));
      }
    levels.push_back(std::move(level));
    above = &levels.back();
  }
  return levels;
}

}  // namespace

Shader::Shader(const Scene& scene, const RenderOptions& options, std::vector<std::string>& warnings)
    : scene_(scene),
      view_(options.view),
      exposureScale_(std::exp2(options.exposure)),
      tone_(options.tone),
      lightmapsReadable_(scene.texcoords1.size() == scene.vertexCount()) {
  const std::string& file = scene.sourcePath;
  for (const Light& light : scene.lights)
    if (light.shadowMaskChannel >= 0) mixedLights_.push_back(&light);
  std::size_t withLightmap = 0, withValidity = 0, used = 0;
  std::vector<bool> isUsed(scene.materials.size(), false);
  for (std::size_t t = 0; t < scene.triangleCount(); ++t)
    if (!scene.triangleDegenerate[t]) isUsed[scene.triangleMaterial[t]] = true;
  for (std::size_t m = 0; m < scene.materials.size(); ++m) {
    if (!isUsed[m]) continue;
    ++used;
    withLightmap += hasTexture(scene, scene.materials[m].lightmapTexture) ? 1 : 0;
    withValidity += hasTexture(scene, scene.materials[m].validityTexture) ? 1 : 0;
  }
  const bool wantsLightmap =
      view_ == RenderView::Lit || view_ == RenderView::Lightmap || view_ == RenderView::Validity;
  if (wantsLightmap && withLightmap > 0 && !lightmapsReadable_) {
    // The importer keeps TEXCOORD_1 only when every primitive has one.
    warnings.push_back(
        "the file has light maps, but not every primitive has TEXCOORD_1; light maps are not "
        "read");
    withLightmap = 0;
  }
  switch (view_) {
    case RenderView::Lit:
      if (withLightmap == 0)
        warnings.push_back(
            "no light map (MOZ_lightmap) in the file; showing albedo + emission, unlit");
      else if (withLightmap < used)
        warnings.push_back(
            fmt::format("{} of {} materials have no light map; they show albedo + emission, unlit",
                        used - withLightmap, used));
      break;
    case RenderView::Lightmap:
      if (withLightmap == 0)
        throw Error(fmt::format(
            "{}: no light map (MOZ_lightmap with TEXCOORD_1) to show; bake the scene first", file));
      if (withLightmap < used)
        warnings.push_back(fmt::format("{} of {} materials have no light map; they show black",
                                       used - withLightmap, used));
      break;
    case RenderView::Charts:
      if (!lightmapsReadable_)
        throw Error(fmt::format(
            "{}: no light-map UVs (TEXCOORD_1 on every primitive) to show charts of", file));
      // The charts as the exported file shows them: export duplicates vertices at chart borders,
      // and only there, so triangles that share a corner (position and TEXCOORD_1) share a chart,
      // even in primitives without shared vertices.
      chartOf_ = uvIslands(scene, scene.texcoords1, IslandLink::Corner);
      break;
    case RenderView::Validity:
      if (withValidity == 0 || !lightmapsReadable_)
        throw Error(fmt::format(
            "{}: no light-map validity mask (extras.lightbake.validityTexture on a material, with "
            "TEXCOORD_1); the bake writes one when its clean-up step has marked invalid texels",
            file));
      if (withValidity < used)
        warnings.push_back(
            fmt::format("{} of {} materials have no validity mask; they show dark grey",
                        used - withValidity, used));
      break;
    case RenderView::Albedo:
      break;
  }
  // Each light map decoded once (E/pi per texel), so lookups filter decoded values as a GPU
  // does; materials that share a page and its encoding share the decoded copy.
  decodedLightmapOf_.assign(scene.materials.size(), -1);
  std::map<std::tuple<int, int, float, float>, std::int32_t> decodedIndex;
  for (std::size_t m = 0; m < scene.materials.size(); ++m) {
    const Material& material = scene.materials[m];
    if (!isUsed[m] || !lightmapsReadable_ || !hasTexture(scene, material.lightmapTexture)) continue;
    const LightmapEncoding& e = material.lightmapEncoding;
    const auto key = std::make_tuple(material.lightmapTexture.image, static_cast<int>(e.encoding),
                                     e.scale, e.rgbmRange);
    const auto [it, inserted] =
        decodedIndex.emplace(key, static_cast<std::int32_t>(decodedLightmaps_.size()));
    decodedLightmapOf_[m] = it->second;
    if (!inserted) continue;
    const Image& image = scene.images[static_cast<std::size_t>(material.lightmapTexture.image)];
    DecodedLightmap page{image.width, image.height, {}};
    page.overPi.resize(static_cast<std::size_t>(image.width) * image.height);
    for (std::size_t i = 0; i < page.overPi.size(); ++i) {
      const std::uint8_t* p = &image.rgba[4 * i];
      page.overPi[i] = decodeLightmapTexel(e, {p[0], p[1], p[2], p[3]});
    }
    decodedLightmaps_.push_back(std::move(page));
  }
  // Mip levels for the colour textures that will be read, as a real-time engine makes them.
  mipLevels_.resize(scene.images.size());
  std::vector<bool> wanted(scene.images.size(), false);
  for (std::size_t m = 0; m < scene.materials.size(); ++m)
    if (isUsed[m])
      for (const TextureRef* ref :
           {&scene.materials[m].baseColorTexture, &scene.materials[m].emissiveTexture})
        if (hasTexture(scene, *ref)) wanted[static_cast<std::size_t>(ref->image)] = true;
  tbb::parallel_for(std::size_t(0), scene.images.size(), [&](std::size_t i) {
    if (wanted[i]) mipLevels_[i] = buildMipLevels(scene.images[i]);
  });
}

Shader::TexturePoint Shader::uv0(std::uint32_t triangle, const glm::vec3& bary,
                                 const Footprint& f) const {
  const glm::uvec3& v = scene_.triangles[triangle];
  const glm::vec2 a = scene_.texcoords0[v.x], b = scene_.texcoords0[v.y],
                  c = scene_.texcoords0[v.z];
  return {bary.x * a + bary.y * b + bary.z * c, f.dx.x * a + f.dx.y * b + f.dx.z * c,
          f.dy.x * a + f.dy.y * b + f.dy.z * c};
}

glm::vec4 Shader::sampleColour(const TextureRef& ref, const TexturePoint& at) const {
  const Image& image = scene_.images[static_cast<std::size_t>(ref.image)];
  const std::vector<Image>& levels = mipLevels_[static_cast<std::size_t>(ref.image)];
  // The level whose texels match the larger of the two steps (OpenGL's choice of lambda).
  const glm::vec2 size(image.width, image.height);
  const float step = std::max(glm::length(at.dx * size), glm::length(at.dy * size));
  const float lod =
      std::isfinite(step) ? std::log2(std::max(step, 1.0f)) : static_cast<float>(levels.size());
  if (!(lod > 0.0f) || levels.empty()) return sampleSrgbTexture(image, ref, at.uv);
  const float clamped = std::min(lod, static_cast<float>(levels.size()));
  const int fine = static_cast<int>(std::floor(clamped));
  auto level = [&](int k) -> const Image& {
    return k == 0 ? image : levels[static_cast<std::size_t>(std::min<int>(k, levels.size())) - 1];
  };
  const glm::vec4 a = sampleSrgbTexture(level(fine), ref, at.uv);
  const float t = clamped - static_cast<float>(fine);
  if (t == 0.0f) return a;
  return glm::mix(a, sampleSrgbTexture(level(fine + 1), ref, at.uv), t);
}

glm::vec2 Shader::uv1(std::uint32_t triangle, const glm::vec3& bary) const {
  if (!lightmapsReadable_) return glm::vec2(0.0f);
  const glm::uvec3& v = scene_.triangles[triangle];
  return bary.x * scene_.texcoords1[v.x] + bary.y * scene_.texcoords1[v.y] +
         bary.z * scene_.texcoords1[v.z];
}

glm::vec4 Shader::baseColor(const Material& m, const TexturePoint& at) const {
  glm::vec4 c = m.baseColorFactor;
  if (hasTexture(scene_, m.baseColorTexture)) c *= sampleColour(m.baseColorTexture, at);
  return c;
}

glm::vec3 Shader::emission(const Material& m, const TexturePoint& at) const {
  glm::vec3 e = m.emission();
  if (e != glm::vec3(0.0f) && hasTexture(scene_, m.emissiveTexture))
    e *= glm::vec3(sampleColour(m.emissiveTexture, at));
  return e;
}

glm::vec3 Shader::lightmapOverPi(const Material& m, glm::vec2 uv, bool& has) const {
  // `m` is always one of scene_.materials.
  const auto material = static_cast<std::size_t>(&m - scene_.materials.data());
  const std::int32_t decoded = decodedLightmapOf_[material];
  has = decoded >= 0;
  if (!has) return glm::vec3(0.0f);
  const DecodedLightmap& page = decodedLightmaps_[static_cast<std::size_t>(decoded)];
  return bilinearLookup(
      page.width, page.height, m.lightmapTexture, uv,
      [&](int x, int y) { return page.overPi[static_cast<std::size_t>(y) * page.width + x]; },
      glm::vec3(0.0f));
}

glm::vec3 Shader::mappedNormal(const Material& m, std::uint32_t triangle, const glm::vec3& surface,
                               const TexturePoint& at) const {
  if (!hasTexture(scene_, m.normalTexture)) return surface;
  const glm::uvec3& v = scene_.triangles[triangle];
  const glm::vec3 e1 = scene_.positions[v.y] - scene_.positions[v.x],
                  e2 = scene_.positions[v.z] - scene_.positions[v.x];
  const glm::vec2 d1 = scene_.texcoords0[v.y] - scene_.texcoords0[v.x],
                  d2 = scene_.texcoords0[v.z] - scene_.texcoords0[v.x];
  const float det = d1.x * d2.y - d2.x * d1.y;
  if (!(std::abs(det) > 1e-12f)) return surface;
  // The tangent along +u; the bitangent cross(N, T), turned round where the UVs are mirrored
  // (+v runs down the image, so "up" in the normal map is -v), as glTF's sample viewer does
  // for meshes without tangents.
  glm::vec3 t = (e1 * d2.y - e2 * d1.y) / det;
  const glm::vec3 dv = (e2 * d1.x - e1 * d2.x) / det;
  t -= surface * glm::dot(surface, t);
  if (!(glm::dot(t, t) > 0.0f)) return surface;
  t = glm::normalize(t);
  glm::vec3 b = glm::cross(surface, t);
  if (glm::dot(b, -dv) < 0.0f) b = -b;
  const Image& image = scene_.images[static_cast<std::size_t>(m.normalTexture.image)];
  const glm::vec4 c = sampleBilinear(image, m.normalTexture, at.uv, [](const std::uint8_t* p) {
    return glm::vec4(p[0], p[1], p[2], p[3]) * (1.0f / 255.0f);
  });
  const glm::vec3 local(2.0f * c.x - 1.0f, 2.0f * c.y - 1.0f, 2.0f * c.z - 1.0f);
  const glm::vec3 n =
      t * (local.x * m.normalScale) + b * (local.y * m.normalScale) + surface * local.z;
  return glm::dot(n, n) > 0.0f ? glm::normalize(n) : surface;
}

float Shader::directionalFactor(const Material& m, std::uint32_t triangle, const glm::vec3& bary,
                                const TexturePoint& at, glm::vec2 lightmapUv) const {
  if (!lightmapsReadable_ || !hasTexture(scene_, m.directionalTexture) ||
      scene_.normals.size() != scene_.positions.size())
    return 1.0f;
  const Image& image = scene_.images[static_cast<std::size_t>(m.directionalTexture.image)];
  const glm::vec3 r = bilinearLookup(
      image.width, image.height, m.directionalTexture, lightmapUv,
      [&](int x, int y) {
        const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
        return decodeDirectionalTexel(p[0], p[1], p[2]);
      },
      glm::vec3(0.0f));
  const glm::uvec3& v = scene_.triangles[triangle];
  const glm::vec3 sum =
      bary.x * scene_.normals[v.x] + bary.y * scene_.normals[v.y] + bary.z * scene_.normals[v.z];
  if (!(glm::dot(sum, sum) > 0.0f)) return 1.0f;
  const glm::vec3 surface = glm::normalize(sum);
  return directionalScale(r, surface, mappedNormal(m, triangle, surface, at));
}

glm::vec3 Shader::mixedLightOverPi(const Material& m, std::uint32_t triangle, const glm::vec3& bary,
                                   glm::vec2 lightmapUv) const {
  if (mixedLights_.empty() || !lightmapsReadable_ || !hasTexture(scene_, m.shadowMaskTexture))
    return glm::vec3(0.0f);
  const Image& image = scene_.images[static_cast<std::size_t>(m.shadowMaskTexture.image)];
  const glm::vec4 mask = bilinearLookup(
      image.width, image.height, m.shadowMaskTexture, lightmapUv,
      [&](int x, int y) {
        const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
        return glm::vec4(p[0], p[1], p[2], p[3]) * (1.0f / 255.0f);
      },
      glm::vec4(1.0f));
  const glm::uvec3& v = scene_.triangles[triangle];
  const glm::vec3 position = bary.x * scene_.positions[v.x] + bary.y * scene_.positions[v.y] +
                             bary.z * scene_.positions[v.z];
  glm::vec3 normal = glm::cross(scene_.positions[v.y] - scene_.positions[v.x],
                                scene_.positions[v.z] - scene_.positions[v.x]);
  if (scene_.normals.size() == scene_.positions.size())
    normal =
        bary.x * scene_.normals[v.x] + bary.y * scene_.normals[v.y] + bary.z * scene_.normals[v.z];
  if (!(glm::dot(normal, normal) > 0.0f)) return glm::vec3(0.0f);
  normal = glm::normalize(normal);
  glm::vec3 sum(0.0f);
  for (const Light* light : mixedLights_) {
    glm::vec3 toLight;
    float distance;
    sum += punctualIrradianceOverPi(*light, position, normal, toLight, distance) *
           mask[light->shadowMaskChannel];
  }
  return sum;
}

glm::vec3 Shader::chartColour(std::uint32_t triangle, glm::vec2 uv) const {
  const Material& m = scene_.materials[scene_.triangleMaterial[triangle]];
  // The checker shows the light map's own texels where the page size is known.
  glm::vec2 texels(64.0f);
  if (hasTexture(scene_, m.lightmapTexture)) {
    const Image& page = scene_.images[static_cast<std::size_t>(m.lightmapTexture.image)];
    texels = glm::vec2(page.width, page.height);
  }
  const glm::vec2 cell = glm::floor(uv * texels);
  const long long x = static_cast<long long>(cell.x), y = static_cast<long long>(cell.y);
  // A chart baked for the back of its double-sided surface (validity level 224) shows diagonal
  // stripes two texels wide instead of the checker.
  bool back = false;
  if (hasTexture(scene_, m.validityTexture)) {
    const std::uint8_t* level = nearestTexel(
        scene_.images[static_cast<std::size_t>(m.validityTexture.image)], m.validityTexture, uv);
    back = level && *level >= kValidityValidAbove && *level < kValidityFrontAbove;
  }
  const bool odd = back ? ((x + y) / 2) % 2 != 0 : (x + y) % 2 != 0;
  return colourOfChart(chartOf_[triangle]) * (odd ? 0.75f : 1.0f);
}

glm::vec3 Shader::validityColour(const Material& m, glm::vec2 uv) const {
  if (!hasTexture(scene_, m.validityTexture)) return glm::vec3(0.1f);
  const std::uint8_t* texel = nearestTexel(
      scene_.images[static_cast<std::size_t>(m.validityTexture.image)], m.validityTexture, uv);
  // The mask holds 255 (valid), 224 (valid, baked for the back of a double-sided surface), 128
  // (covered, inside geometry) or 0 (uncovered), as encodeValidityPng writes it; levels are read
  // halfway between.
  const int level = texel ? texel[0] : 0;
  if (level >= kValidityValidAbove) {
    // Valid: the light map in grey, so the mask can be read against the lighting.
    bool has = false;
    const glm::vec3 light = toneMap(lightmapOverPi(m, uv, has) * exposureScale_, tone_);
    const float grey = has ? 0.25f + 0.5f * luminance(light) : 0.5f;
    // Baked for its back side: violet-grey.
    return level >= kValidityFrontAbove ? glm::vec3(grey) : grey * glm::vec3(1.0f, 0.7f, 1.0f);
  }
  return level >= kValidityCoveredAbove
             ? glm::vec3(1.0f, 0.0f, 0.0f)   // covered, inside geometry
             : glm::vec3(0.0f, 0.3f, 1.0f);  // no triangle touches it: a bake bug
}

bool Shader::keeps(std::uint32_t triangle, const glm::vec3& bary) const {
  const Material& m = scene_.materials[scene_.triangleMaterial[triangle]];
  if (m.alphaMode != AlphaMode::Mask) return true;
  // The full-size level: the cut-out is decided while rasterizing, before any footprint.
  return baseColor(m, uv0(triangle, bary, Footprint{})).a >= m.alphaCutoff;
}

float Shader::opacity(std::uint32_t triangle, const glm::vec3& bary) const {
  const Material& m = scene_.materials[scene_.triangleMaterial[triangle]];
  if (m.alphaMode != AlphaMode::Blend) return 1.0f;
  return std::clamp(baseColor(m, uv0(triangle, bary, Footprint{})).a, 0.0f, 1.0f);
}

glm::vec3 Shader::shade(std::uint32_t triangle, const glm::vec3& bary,
                        const Footprint& footprint) const {
  const Material& m = scene_.materials[scene_.triangleMaterial[triangle]];
  switch (view_) {
    case RenderView::Lit: {
      const TexturePoint uv = uv0(triangle, bary, footprint);
      const glm::vec3 albedo(baseColor(m, uv));
      bool has = false;
      const glm::vec2 lightmapUv = uv1(triangle, bary);
      glm::vec3 light = lightmapOverPi(m, lightmapUv, has);
      if (has)
        light = light * directionalFactor(m, triangle, bary, uv, lightmapUv) +
                mixedLightOverPi(m, triangle, bary, lightmapUv);
      // Without a light map the surface shows its albedo, as an unlit material would.
      return albedo * (has ? light : glm::vec3(1.0f)) + emission(m, uv);
    }
    case RenderView::Lightmap: {
      bool has = false;
      const glm::vec2 lightmapUv = uv1(triangle, bary);
      const glm::vec3 light = lightmapOverPi(m, lightmapUv, has);
      return has ? light * directionalFactor(m, triangle, bary, uv0(triangle, bary, footprint),
                                             lightmapUv) +
                       mixedLightOverPi(m, triangle, bary, lightmapUv)
                 : light;
    }
    case RenderView::Albedo:
      return glm::vec3(baseColor(m, uv0(triangle, bary, footprint)));
    case RenderView::Charts:
      return chartColour(triangle, uv1(triangle, bary));
    case RenderView::Validity:
      return validityColour(m, uv1(triangle, bary));
  }
  return glm::vec3(0.0f);
}

glm::vec3 Shader::display(const glm::vec3& linear, float exposureScale) const {
  if (toneMapped()) return toneMap(linear * exposureScale, tone_);
  return glm::clamp(linear, glm::vec3(0.0f), glm::vec3(1.0f));
}

}  // namespace renderer
}  // namespace lightbake

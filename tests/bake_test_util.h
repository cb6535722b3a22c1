// Bake tests' helpers: a scene built in code, baked in one call, and its light maps read at world
// points in the shape of ericw-tools' CheckFaceLuxelAtPoint, so that a bake test reads as one
// sentence: "the texel at this point, facing up, holds E/pi this, within that".
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <type_traits>
#include <vector>

#include <lightbake/bake.h>
#include <lightbake/pack.h>
#include <lightbake/raster.h>
#include <lightbake/unwrap.h>

#include "test_scenes.h"

namespace lightbake::test {

// What bakeScene made: the atlas, the texel samples as rasterized (one per texel, before
// unocclude moves any) and the bake's result.
struct Baked {
  Atlas atlas;
  std::vector<TexelSamples> samples;
  BakeResult result;
};

// Direct light only, one sample per texel: exact for lights without a size.
inline BakeOptions directOnly() {
  BakeOptions o;
  o.bounces = 0;
  o.samples = 1;
  return o;
}

// `scene` unwrapped at `texelsPerUnit` and packed with the default options.
inline Atlas packAt(const Scene& scene, float texelsPerUnit) {
  UnwrapOptions uo;
  uo.texelsPerUnit = texelsPerUnit;
  return pack(scene, unwrap(scene, uo), PackOptions{});
}

inline Baked bakeScene(const Scene& scene, float texelsPerUnit,
                       BakeOptions options = directOnly()) {
  Baked b;
  b.atlas = packAt(scene, texelsPerUnit);
  b.samples = rasterizeTexels(scene, b.atlas);
  b.result = bake(scene, b.atlas, options);
  return b;
}

// A plane that texel samples lie on: a point of it and its unit normal (the side they face).
struct Plane {
  glm::vec3 point, normal;
};
// The test scenes' floor: y = 0, facing up.
inline const Plane kFloor{glm::vec3(0.0f), glm::vec3(0.0f, 1.0f, 0.0f)};

// A covered texel as a test reads it.
struct TexelView {
  std::size_t page = 0, index = 0;         // index = y x width + x on the page
  int x = 0, y = 0;                        // column and row
  std::int32_t triangle = -1;              // the Scene triangle of its sample
  glm::vec3 position{0.0f};                // its sample as rasterized, metres
  glm::vec3 value{0.0f};                   // E/pi
  const LightmapPage* lightmap = nullptr;  // its page as baked
  const TexelSamples* baked = nullptr;     // its page's samples as baked (unoccluded, sub-samples)
};

inline TexelView texelView(const Baked& b, std::size_t page, std::size_t index) {
  const TexelSamples& s = b.samples[page];
  TexelView t;
  t.page = page;
  t.index = index;
  t.x = static_cast<int>(index % static_cast<std::size_t>(s.width));
  t.y = static_cast<int>(index / static_cast<std::size_t>(s.width));
  t.triangle = s.triangle[index];
  t.position = s.position[index];
  t.lightmap = &b.result.pages[page];
  t.baked = &b.result.samples[page];
  t.value = t.lightmap->irradianceOverPi[index];
  return t;
}

// Calls check(texel) for every covered texel whose sample lies on `plane` (within 0.1 mm, its
// geometric normal within 8 degrees of the plane's), or check(position, value) when that is
// what it takes. Returns how many texels it saw.
template <typename Check>
int forEachTexelOn(const Baked& b, const Plane& plane, Check check) {
  int count = 0;
  for (std::size_t p = 0; p < b.samples.size(); ++p) {
    const TexelSamples& s = b.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0 || glm::dot(s.geometricNormal[i], plane.normal) < 0.99f ||
          std::abs(glm::dot(s.position[i] - plane.point, plane.normal)) > 1e-4f)
        continue;
      if constexpr (std::is_invocable_v<Check, const TexelView&>)
        check(texelView(b, p, i));
      else
        check(s.position[i], b.result.pages[p].irradianceOverPi[i]);
      ++count;
    }
  }
  return count;
}

// The texel that holds world `point` on a surface facing `normal`: the light-map texel whose
// square holds the point's light-map UV on the triangle under it (a triangle facing within 8
// degrees of `normal`, the point within 0.1 mm of its plane). Nothing when no such triangle
// holds the point, or its texel is not covered.
inline std::optional<TexelView> texelAt(const Scene& scene, const Baked& b, const glm::vec3& point,
                                        const glm::vec3& normal) {
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const glm::dvec3 a = corner(scene, t, 0), e1 = corner(scene, t, 1) - a,
                     e2 = corner(scene, t, 2) - a, d = glm::dvec3(point) - a;
    const glm::dvec3 n = glm::normalize(glm::cross(e1, e2));
    if (glm::dot(n, glm::dvec3(normal)) < 0.99 || std::abs(glm::dot(d, n)) > 1e-4) continue;
    const double d11 = glm::dot(e1, e1), d12 = glm::dot(e1, e2), d22 = glm::dot(e2, e2);
    const double q1 = glm::dot(d, e1), q2 = glm::dot(d, e2), det = d11 * d22 - d12 * d12;
    const double v = (d22 * q1 - d12 * q2) / det, w = (d11 * q2 - d12 * q1) / det;
    if (v < -1e-9 || w < -1e-9 || v + w > 1.0 + 1e-9) continue;
    glm::dvec2 q[3];
    atlasTexels(b.atlas, t, q);
    const glm::dvec2 uv = (1.0 - v - w) * q[0] + v * q[1] + w * q[2];
    const auto page = static_cast<std::size_t>(pageOf(b.atlas, t));
    const TexelSamples& s = b.samples[page];
    const int x = static_cast<int>(std::floor(uv.x)), y = static_cast<int>(std::floor(uv.y));
    if (x < 0 || y < 0 || x >= s.width || y >= s.height) return std::nullopt;
    const std::size_t index = static_cast<std::size_t>(y) * s.width + x;
    if (s.triangle[index] < 0) return std::nullopt;
    return texelView(b, page, index);
  }
  return std::nullopt;
}

// ericw-tools' CheckFaceLuxelAtPoint: the texel at world `point` on the surface facing `normal`
// holds E/pi `expected`, each channel within `tolerance`. A texel's value is E/pi at its sample,
// which lies within the texel's square of the point: `tolerance` covers what the light changes
// over that, and the noise of the sample count. Failures are reported at the caller's line.
inline void expectTexelAt(const Scene& scene, const Baked& b, const glm::vec3& point,
                          const glm::vec3& normal, const glm::vec3& expected, float tolerance,
                          const char* file = __builtin_FILE(), int line = __builtin_LINE()) {
  const std::optional<TexelView> t = texelAt(scene, b, point, normal);
  if (!t) {
    ADD_FAILURE_AT(file, line) << "no covered texel at (" << point.x << ", " << point.y << ", "
                               << point.z << ") facing (" << normal.x << ", " << normal.y << ", "
                               << normal.z << ")";
    return;
  }
  for (int c = 0; c < 3; ++c)
    if (!(std::abs(t->value[c] - expected[c]) <= tolerance))
      ADD_FAILURE_AT(file, line) << "texel " << t->x << ", " << t->y << " of page " << t->page
                                 << " at (" << point.x << ", " << point.y << ", " << point.z
                                 << "), sample at (" << t->position.x << ", " << t->position.y
                                 << ", " << t->position.z << "): channel " << c << " is "
                                 << t->value[c] << ", expected " << expected[c] << " within "
                                 << tolerance;
}

}  // namespace lightbake::test

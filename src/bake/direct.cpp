// Direct light from punctual lights, one shadow ray per light per texel.
#include <lightbake/bake.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "trace/ray_tracer.h"

namespace lightbake {

namespace {
constexpr float kInvPi = 0.318309886183790671538f;
}

glm::vec3 punctualIrradianceOverPi(const Light& light, const glm::vec3& position,
                                   const glm::vec3& normal, glm::vec3& toLight, float& distance) {
  glm::vec3 received(0.0f);  // irradiance on a surface facing the light
  if (light.type == LightType::Directional) {
    toLight = -light.direction;
    distance = std::numeric_limits<float>::infinity();
    received = light.color * light.intensity;  // lux
  } else {
    const glm::vec3 d = light.position - position;
    distance = glm::length(d);
    if (!(distance > 0)) return glm::vec3(0.0f);
    toLight = d / distance;
    // KHR_lights_punctual's recommended range falloff on top of the inverse square law.
    float attenuation = 1.0f / (distance * distance);
    if (light.rangeMetres > 0) {
      const float r = distance / light.rangeMetres;
      attenuation *= std::clamp(1.0f - r * r * r * r, 0.0f, 1.0f);
    }
    if (light.type == LightType::Spot) {
      // KHR_lights_punctual: smooth falloff between the cone angles, squared.
      const float cosOuter = std::cos(light.outerConeAngle);
      const float cosInner = std::cos(light.innerConeAngle);
      const float scale = 1.0f / std::max(0.001f, cosInner - cosOuter);
      const float offset = -cosOuter * scale;
      const float cd = glm::dot(light.direction, -toLight);
      const float angular = std::clamp(cd * scale + offset, 0.0f, 1.0f);
      attenuation *= angular * angular;
    }
    received = light.color * light.intensity * attenuation;  // candela / m^2 = lux
  }
  const float cosine = glm::dot(normal, toLight);
  return cosine > 0 ? received * (cosine * kInvPi) : glm::vec3(0.0f);
}

BakeResult bake(const Scene& scene, const Atlas& atlas, const BakeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<tbb::global_control> threadLimit;
  if (options.threads > 0)
    threadLimit = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(options.threads));

  const std::vector<TexelSamples> samples = rasterizeTexels(scene, atlas);
  const RayTracer tracer(scene);
  BakeResult result;
  std::atomic<std::uint64_t> rays{0};
  for (const TexelSamples& s : samples) {
    LightmapPage page;
    page.width = s.width;
    page.height = s.height;
    page.irradianceOverPi.assign(s.triangle.size(), glm::vec3(0.0f));
    page.covered.assign(s.triangle.size(), 0);
    // Rows in parallel; each texel's value depends on that texel alone, so any split gives the
    // same bytes.
    tbb::parallel_for(0, s.height, [&](int y) {
      setTracingFloatMode();
      std::uint64_t traced = 0;
      for (int x = 0; x < s.width; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
        if (s.triangle[i] < 0) continue;
        page.covered[i] = 1;
        const glm::vec3 p = s.position[i], n = s.normal[i], ng = s.geometricNormal[i];
        // Lift the origin off the surface on the side the light is on.
        const float offset = tracer.originOffset(p);
        glm::vec3 sum(0.0f);
        for (const Light& light : scene.lights) {
          glm::vec3 toLight;
          float distance;
          const glm::vec3 e = punctualIrradianceOverPi(light, p, n, toLight, distance);
          if (e == glm::vec3(0.0f)) continue;
          const float side = glm::dot(ng, toLight) >= 0 ? 1.0f : -1.0f;
          const glm::vec3 origin = p + side * offset * ng;
          const float tFar = std::isinf(distance) ? std::numeric_limits<float>::infinity()
                                                  : distance * (1.0f - 1e-4f);
          ++traced;
          if (!tracer.occluded(origin, toLight, 0.0f, tFar)) sum += e;
        }
        page.irradianceOverPi[i] = sum;
      }
      rays += traced;
    });
    for (std::uint8_t c : page.covered) result.stats.texels += c;
    result.pages.push_back(std::move(page));
  }
  result.stats.shadowRays = rays.load();
  result.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightbake

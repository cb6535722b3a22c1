#include "bake/unocclude.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace lightbake {

namespace {

// Under this |determinant| (texel units squared, twice the triangle's area in the light map)
// the UVs have no area to take axes from.
constexpr double kMinimumUvDeterminant = 1e-12;
// A diagonal ray reaches sqrt 2 texels, to the corner of the texel's bilinear footprint.
constexpr float kSqrt2 = 1.41421356f;
// How far past the face a moved sample goes: this many origin offsets at the face, so that the
// bake's own ray offsets cannot cross it back, or this share of a texel when that is more.
constexpr float kPushOriginOffsets = 4.0f;
constexpr float kPushPerTexel = 0.01f;

// Unit directions along the UV axes of triangle t on its page (world-space change per texel of
// u and of v), so that the rays follow the texel grid whatever way the chart was turned.
// Falls back to any frame of the plane where the UVs have no area.
void texelAxes(const Scene& scene, const Atlas& atlas, const TexelSamples& page, std::uint32_t t,
               const glm::vec3& normal, glm::vec3& uAxis, glm::vec3& vAxis) {
  const glm::uvec3 v = scene.triangles[t];
  const glm::dvec3 e1 = glm::dvec3(scene.positions[v.y]) - glm::dvec3(scene.positions[v.x]);
  const glm::dvec3 e2 = glm::dvec3(scene.positions[v.z]) - glm::dvec3(scene.positions[v.x]);
  const glm::dvec2 size(page.width, page.height);
  const glm::dvec2 uv0 = glm::dvec2(atlas.uvs.cornerUVs[3 * t]) * size;
  const glm::dvec2 d1 = glm::dvec2(atlas.uvs.cornerUVs[3 * t + 1]) * size - uv0;
  const glm::dvec2 d2 = glm::dvec2(atlas.uvs.cornerUVs[3 * t + 2]) * size - uv0;
  const double det = d1.x * d2.y - d2.x * d1.y;
  if (std::abs(det) > kMinimumUvDeterminant) {
    const glm::dvec3 dPdu = (e1 * d2.y - e2 * d1.y) / det;
    const glm::dvec3 dPdv = (e2 * d1.x - e1 * d2.x) / det;
    if (glm::length(dPdu) > 0 && glm::length(dPdv) > 0) {
      uAxis = glm::vec3(glm::normalize(dPdu));
      vAxis = glm::vec3(glm::normalize(dPdv));
      return;
    }
  }
  const glm::vec3 helper =
      std::abs(normal.x) > 0.5f ? glm::vec3(0.0f, 1.0f, 0.0f) : glm::vec3(1.0f, 0.0f, 0.0f);
  uAxis = glm::normalize(glm::cross(helper, normal));
  vAxis = glm::cross(normal, uAxis);
}

// The texel's UV axes and their diagonals, both ways: the directions along the surface that
// unocclude and the open-gap probe cast in. The first four run along an axis.
std::array<glm::vec3, 8> alongSurface(const glm::vec3& u, const glm::vec3& v) {
  const glm::vec3 d1 = glm::normalize(u + v), d2 = glm::normalize(u - v);
  return {u, -u, v, -v, d1, -d1, d2, -d2};
}

}  // namespace

std::uint64_t unoccludeTexels(const Scene& scene, const Atlas& atlas, const RayTracer& tracer,
                              std::vector<TexelSamples>& pages) {
  std::vector<glm::vec3> faceNormal(scene.triangles.size(), glm::vec3(0.0f));
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const glm::uvec3 v = scene.triangles[t];
    const glm::vec3 n = glm::cross(scene.positions[v.y] - scene.positions[v.x],
                                   scene.positions[v.z] - scene.positions[v.x]);
    if (glm::length(n) > 0) faceNormal[t] = glm::normalize(n);
  }
  // One sample: moved past the nearest single-sided face it is behind, if any. The same rule for
  // a texel's centre and its sub-samples, each on its own triangle's plane.
  auto unocclude = [&](const TexelSamples& page, std::uint32_t t, glm::vec3& position,
                       const glm::vec3& n) {
    const glm::vec3 p = position;
    const float texelWorld =
        1.0f / (atlas.charts.texelsPerUnit * scene.instances[scene.triangleInstance[t]].texelScale);
    glm::vec3 u, v;
    texelAxes(scene, atlas, page, t, n, u, v);
    const float diagonal = kSqrt2 * texelWorld;
    const std::array<glm::vec3, 8> directions = alongSurface(u, v);
    const glm::vec3 origin = p + tracer.originOffset(p) * n;
    float nearest = std::numeric_limits<float>::infinity();
    glm::vec3 exit(0.0f);
    for (std::size_t k = 0; k < directions.size(); ++k) {
      const glm::vec3& direction = directions[k];
      const RayTracer::Hit hit =
          tracer.intersect(origin, direction, 0.0f, k < 4 ? texelWorld : diagonal);
      if (hit.triangle < 0 || !(hit.distance < nearest)) continue;
      const auto h = static_cast<std::size_t>(hit.triangle);
      const glm::vec3& blocker = faceNormal[h];
      // A front face in the way is an ordinary neighbour; only a single-sided face seen
      // from behind says the sample is inside something.
      if (glm::dot(blocker, direction) <= 0 ||
          scene.materials[scene.triangleMaterial[h]].doubleSided)
        continue;
      nearest = hit.distance;
      const glm::vec3 onBlocker = origin + direction * hit.distance;
      const float push =
          std::max(kPushOriginOffsets * tracer.originOffset(onBlocker), kPushPerTexel * texelWorld);
      const glm::vec3 past = onBlocker + push * blocker;
      exit = past - glm::dot(past - p, n) * n;
    }
    if (!(nearest < std::numeric_limits<float>::infinity())) return false;
    position = exit;
    return true;
  };
  std::uint64_t moved = 0;
  for (TexelSamples& page : pages) {
    const auto perTexel = static_cast<std::size_t>(page.subSamplesPerTexel());
    const bool hasSubSamples = !page.subTriangle.empty();
    std::vector<std::uint8_t> pageMoved(page.triangle.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, page.triangle.size(), 1024),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        const TracingFloatMode floatMode;
                        for (std::size_t i = range.begin(); i != range.end(); ++i) {
                          if (page.triangle[i] < 0) continue;
                          bool any = unocclude(page, static_cast<std::uint32_t>(page.triangle[i]),
                                               page.position[i], page.geometricNormal[i]);
                          for (std::size_t k = i * perTexel;
                               hasSubSamples && k < (i + 1) * perTexel; ++k)
                            if (page.subTriangle[k] >= 0 &&
                                unocclude(page, static_cast<std::uint32_t>(page.subTriangle[k]),
                                          page.subPosition[k], page.subGeometricNormal[k]))
                              any = true;
                          pageMoved[i] = any ? 1 : 0;
                        }
                      });
    for (std::uint8_t m : pageMoved) moved += m;
  }
  return moved;
}

void markOpenTexels(const Scene& scene, const Atlas& atlas, const RayTracer& tracer,
                    const std::vector<TexelSamples>& samples, std::vector<LightmapPage>& pages) {
  for (std::size_t p = 0; p < pages.size() && p < samples.size(); ++p) {
    LightmapPage& page = pages[p];
    const TexelSamples& s = samples[p];
    page.open.assign(s.triangle.size(), 0);
    if (page.backfaceFraction.size() != s.triangle.size()) continue;
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, s.triangle.size(), 256),
        [&](const tbb::blocked_range<std::size_t>& range) {
          const TracingFloatMode floatMode;
          for (std::size_t i = range.begin(); i != range.end(); ++i) {
            if (s.triangle[i] < 0 || !(page.backfaceFraction[i] > 0.0f)) continue;
            const auto t = static_cast<std::uint32_t>(s.triangle[i]);
            const glm::vec3& n = s.geometricNormal[i];
            glm::vec3 u, v;
            texelAxes(scene, atlas, s, t, n, u, v);
            const std::array<glm::vec3, 8> directions = alongSurface(u, v);
            const glm::vec3 origin = s.position[i] + tracer.originOffset(s.position[i]) * n;
            int out = 0;
            for (const glm::vec3& d : directions) {
              const RayTracer::Hit hit =
                  tracer.intersect(origin, d, 0.0f, std::numeric_limits<float>::infinity());
              if (hit.triangle < 0) {
                ++out;
                continue;
              }
              const auto h = static_cast<std::size_t>(hit.triangle);
              const glm::uvec3 c = scene.triangles[h];
              const glm::vec3 face = glm::cross(scene.positions[c.y] - scene.positions[c.x],
                                                scene.positions[c.z] - scene.positions[c.x]);
              if (glm::dot(face, d) <= 0.0f ||
                  scene.materials[scene.triangleMaterial[h]].doubleSided)
                ++out;
            }
            page.open[i] = out >= 4 ? 1 : 0;
          }
        });
  }
}

}  // namespace lightbake

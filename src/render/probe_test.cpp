// `lightbake render --probe-test` (render.h): spheres lit by the interpolated light probes, drawn
// over a render, so that a user sees the light a moving object would get at those points.
#include <algorithm>
#include <cmath>

#include <lightbake/render.h>

namespace lightbake {

void drawProbeSpheres(RenderResult& image, const ProbeSet& probes,
                      const std::vector<glm::vec3>& points, float radius, float albedo,
                      ToneCurve tone) {
  const float exposureScale = std::exp2(image.exposure);
  const glm::mat3 worldFromCamera(image.camera.worldFromCamera);
  const glm::vec3 up = glm::normalize(worldFromCamera[1]);
  // Nearest last, so that a nearer sphere covers a farther one.
  std::vector<std::pair<float, glm::vec3>> order;
  for (const glm::vec3& p : points) {
    const glm::vec3 c = projectToImage(image.camera, image.width, image.height, p);
    if (c.z > 0) order.emplace_back(c.z, p);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (const auto& [depth, point] : order) {
    const ShCoefficients sh = interpolateProbes(probes, point);
    const glm::vec3 c = projectToImage(image.camera, image.width, image.height, point);
    const glm::vec3 top =
        projectToImage(image.camera, image.width, image.height, point + radius * up);
    const float r = glm::length(glm::vec2(top) - glm::vec2(c));
    if (!(r >= 0.5f)) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(c.x - r)));
    const int x1 = std::min(image.width - 1, static_cast<int>(std::ceil(c.x + r)));
    const int y0 = std::max(0, static_cast<int>(std::floor(c.y - r)));
    const int y1 = std::min(image.height - 1, static_cast<int>(std::ceil(c.y + r)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        // The pixel's centre on the sphere's disc, and the sphere's normal there (camera space:
        // +X right, +Y up, +Z towards the camera)
        const float dx = (static_cast<float>(x) + 0.5f - c.x) / r;
        const float dy = (static_cast<float>(y) + 0.5f - c.y) / r;
        const float d2 = dx * dx + dy * dy;
        if (d2 > 1.0f) continue;
        const glm::vec3 n =
            glm::normalize(worldFromCamera * glm::vec3(dx, -dy, std::sqrt(1.0f - d2)));
        const glm::vec3 linear = albedo * shIrradianceOverPi(sh, n);
        const std::size_t i = static_cast<std::size_t>(y) * image.width + x;
        image.linear[i] = linear;
        image.display[i] = toneMap(linear * exposureScale, tone);
        image.coverage[i] = 1.0f;
      }
  }
}

}  // namespace lightbake

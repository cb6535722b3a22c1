// The render's display transform: the tone curve that turns lit radiance into display values
// (render.h). Encoding the image into files is output's (src/output/render_images.cpp).
#include <lightbake/render.h>

namespace lightbake {

glm::vec3 toneMapAces(const glm::vec3& radiance) {
  const glm::vec3 x = glm::max(radiance, glm::vec3(0.0f));
  const glm::vec3 mapped = x * (2.51f * x + 0.03f) / (x * (2.43f * x + 0.59f) + 0.14f);
  return glm::clamp(mapped, glm::vec3(0.0f), glm::vec3(1.0f));
}

}  // namespace lightbake

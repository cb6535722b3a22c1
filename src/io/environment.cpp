#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <stb_image.h>

#include <lightbake/bake.h>
#include <lightbake/error.h>
#include <lightbake/io.h>

#include "core/file_util.h"

namespace lightbake {

EnvironmentMap loadEnvironmentMap(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = readFileBytes(path);
  int w = 0, h = 0, channels = 0;
  float* pixels =
      stbi_loadf_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &channels, 3);
  if (!pixels)
    throw Error(fmt::format("{}: not a readable sky image: {}", path.string(),
                            stbi_failure_reason() ? stbi_failure_reason() : "unknown format"));
  EnvironmentMap map;
  map.width = w;
  map.height = h;
  map.radiance.resize(static_cast<std::size_t>(w) * h);
  bool finite = true;
  for (std::size_t i = 0; i < map.radiance.size(); ++i) {
    map.radiance[i] = glm::vec3(pixels[3 * i], pixels[3 * i + 1], pixels[3 * i + 2]);
    finite &= std::isfinite(pixels[3 * i] + pixels[3 * i + 1] + pixels[3 * i + 2]) &&
              pixels[3 * i] >= 0 && pixels[3 * i + 1] >= 0 && pixels[3 * i + 2] >= 0;
  }
  stbi_image_free(pixels);
  if (!finite)
    throw Error(fmt::format("{}: the sky image has negative or non-finite values", path.string()));
  return map;
}

glm::vec3 EnvironmentMap::lookup(const glm::vec3& d) const {
  if (width <= 0 || height <= 0) return glm::vec3(0.0f);
  constexpr float kPi = 3.14159265358979f;
  const float u = 0.5f + std::atan2(d.x, -d.z) / (2.0f * kPi);
  const float v = std::acos(std::clamp(d.y, -1.0f, 1.0f)) / kPi;
  const int x = std::clamp(static_cast<int>(u * static_cast<float>(width)), 0, width - 1);
  const int y = std::clamp(static_cast<int>(v * static_cast<float>(height)), 0, height - 1);
  return radiance[static_cast<std::size_t>(y) * width + x];
}

}  // namespace lightbake

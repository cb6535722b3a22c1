// Debug images of an atlas: each chart of a page in its own colour, drawn with the same
// conservative coverage that the raster stage uses, so that what shows is what gets texels.
#include <lightbake/output.h>

#include "core/image.h"
#include "geometry/coverage.h"

namespace lightbake {
namespace {

// Texels no chart covers: dark grey, so that charts of any colour stand out.
constexpr std::uint8_t kBackground = 24;
// Knuth's multiplicative hash constant (2^32 / golden ratio): neighbouring chart numbers get
// unrelated colours.
constexpr std::uint32_t kColourHash = 2654435761u;
// Each channel from kChannelFloor up to kChannelFloor + kChannelSpread: bright enough to read
// against the background.
constexpr int kChannelFloor = 96;
constexpr std::uint32_t kChannelSpread = 127;

}  // namespace

std::vector<std::uint8_t> chartDebugPng(const Scene& scene, const Atlas& atlas, int page) {
  const PageSize size = atlas.pages.at(static_cast<std::size_t>(page));
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(size.width) * size.height * 3,
                                kBackground);
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const std::int32_t chart = atlas.charts.chartOfTriangle[t];
    if (chart < 0 || atlas.uvs.trianglePage[t] != page || scene.triangleDegenerate[t]) continue;
    std::uint32_t h = static_cast<std::uint32_t>(chart) * kColourHash;
    const std::uint8_t base[3] = {
        static_cast<std::uint8_t>(kChannelFloor + (h & kChannelSpread)),
        static_cast<std::uint8_t>(kChannelFloor + ((h >> 8) & kChannelSpread)),
        static_cast<std::uint8_t>(kChannelFloor + ((h >> 16) & kChannelSpread))};
    glm::vec2 q[3];
    for (int k = 0; k < 3; ++k)
      q[k] = atlas.uvs.cornerUVs[3 * t + k] * glm::vec2(size.width, size.height);
    // Every other texel three quarters as bright: a checker that shows the texel grid.
    forEachCoveredTexel(q, size.width, size.height, [&](int x, int y) {
      const bool odd = ((x + y) & 1) != 0;
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * size.width + x) * 3];
      for (int c = 0; c < 3; ++c) p[c] = odd ? static_cast<std::uint8_t>(base[c] * 3 / 4) : base[c];
    });
  }
  return encodePng(size.width, size.height, 3, rgb.data());
}

}  // namespace lightbake

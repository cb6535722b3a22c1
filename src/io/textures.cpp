// Textures within the memory budget: sized from their headers before they are decoded, and
// halved until they fit LoadOptions::maxTextureSize.
#include <algorithm>
#include <limits>

#include <fmt/format.h>
#include <stb_image.h>

#include <lightbake/memory.h>

#include "core/image.h"
#include "io/import_internal.h"

namespace lightbake {

namespace {

// stb_image refuses a side past 2^24; a texture this large in pixels (16384^2) is past what
// any real-time engine loads, so one declaring more is refused before it is decoded.
constexpr std::uint64_t kMaxTexturePixels = std::uint64_t(1) << 28;

// Halves `image` (2 x 2 box filter; an odd last row or column is averaged over what it has).
void halve(Image& image) {
  const int w = std::max(1, image.width / 2), h = std::max(1, image.height / 2);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 4; ++c) {
        int sum = 0, count = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int sx = 2 * x + dx, sy = 2 * y + dy;
            if (sx >= image.width || sy >= image.height) continue;
            sum += image.rgba[(static_cast<std::size_t>(sy) * image.width + sx) * 4 + c];
            ++count;
          }
        out[(static_cast<std::size_t>(y) * w + x) * 4 + c] =
            static_cast<std::uint8_t>((sum + count / 2) / count);
      }
  image.width = w;
  image.height = h;
  image.rgba = std::move(out);
}

}  // namespace

bool decodeTexture(const std::uint8_t* bytes, std::size_t size, const std::string& what,
                   const LoadOptions& options, MemoryBudget& budget, Image& out, std::string& why,
                   std::vector<std::string>& warnings) {
  int width = 0, height = 0, channels = 0;
  if (size > 0 && size <= static_cast<std::size_t>(std::numeric_limits<int>::max()) &&
      stbi_info_from_memory(bytes, static_cast<int>(size), &width, &height, &channels)) {
    const std::uint64_t pixels =
        static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height);
    if (pixels > kMaxTexturePixels) {
      why = fmt::format(
          "its header declares {} x {} pixels, more than the {} that lightbake "
          "decodes",
          width, height, kMaxTexturePixels);
      return false;
    }
    // stb's RGBA pixels and the copy decodeImage keeps, both alive for a moment.
    budget.checkTransient(2 * 4 * pixels,
                          fmt::format("{}, {} x {} pixels, decoded", what, width, height));
  }
  if (!decodeImage(bytes, size, out, why)) return false;
  const int original = std::max(out.width, out.height);
  if (original > options.maxTextureSize) {
    const int w = out.width, h = out.height;
    while (std::max(out.width, out.height) > options.maxTextureSize) halve(out);
    warnings.push_back(fmt::format(
        "{} is {} x {} pixels; baked and previewed at {} x {} (LoadOptions::maxTextureSize {})",
        what, w, h, out.width, out.height, options.maxTextureSize));
  }
  budget.charge(out.rgba.size(), what);
  return true;
}

}  // namespace lightbake

// Textures within the memory budget: sized from their headers before they are decoded, and
// halved until they fit LoadOptions::maxTextureSize.
#include <algorithm>
#include <cstring>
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

// `rgba` (width x height) halved with a 2 x 2 box filter; an odd last row or column is averaged
// over what it has.
Image halved(const std::uint8_t* rgba, int width, int height) {
  Image out;
  out.width = std::max(1, width / 2);
  out.height = std::max(1, height / 2);
  out.rgba.resize(static_cast<std::size_t>(out.width) * out.height * 4);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 4; ++c) {
        int sum = 0, count = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int sx = 2 * x + dx, sy = 2 * y + dy;
            if (sx >= width || sy >= height) continue;
            sum += rgba[(static_cast<std::size_t>(sy) * width + sx) * 4 + c];
            ++count;
          }
        out.rgba[(static_cast<std::size_t>(y) * out.width + x) * 4 + c] =
            static_cast<std::uint8_t>((sum + count / 2) / count);
      }
  return out;
}

// Puts `pixels`'s size and texels in `image`, keeping its name.
void takePixels(Image& image, Image&& pixels) {
  image.width = pixels.width;
  image.height = pixels.height;
  image.rgba = std::move(pixels.rgba);
}

// Decodes a texture known to be larger than `maxSide`, halving it straight from stb's pixels so
// that no full-size copy is made.
bool decodeHalving(const std::uint8_t* bytes, std::size_t size, int maxSide, Image& out,
                   std::string& why) {
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load_from_memory(bytes, static_cast<int>(size), &w, &h, &channels, 4);
  if (!pixels) {
    const char* reason = stbi_failure_reason();
    why = reason && *reason ? reason : "truncated or corrupt";
    return false;
  }
  takePixels(out, halved(pixels, w, h));
  stbi_image_free(pixels);
  while (std::max(out.width, out.height) > maxSide)
    takePixels(out, halved(out.rgba.data(), out.width, out.height));
  return true;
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
      why = fmt::format("declares {} x {} pixels, more than the 2^28 that lightbake decodes", width,
                        height);
      return false;
    }
    const bool shrinks = std::max(width, height) > options.maxTextureSize;
    // stb's RGBA pixels, and the copy decodeImage keeps (a quarter of it when halved at once);
    // stb's GIF decoder holds three frames of its own (the image, its background, its history).
    const bool gif = size >= 4 && std::memcmp(bytes, "GIF8", 4) == 0;
    const std::uint64_t perPixel = (shrinks ? 5 : 8) + (gif ? 9 : 0);
    budget.checkTransient(perPixel * pixels,
                          fmt::format("{}, {} x {} pixels, decoded", what, width, height));
    if (shrinks && !stbi_is_hdr_from_memory(bytes, static_cast<int>(size))) {
      if (!decodeHalving(bytes, size, options.maxTextureSize, out, why)) return false;
      warnings.push_back(fmt::format(
          "{} is {} x {} pixels; baked and previewed at {} x {} (LoadOptions::maxTextureSize {})",
          what, width, height, out.width, out.height, options.maxTextureSize));
      budget.charge(out.rgba.size(), what);
      return true;
    }
  }
  if (!decodeImage(bytes, size, out, why)) return false;
  const int original = std::max(out.width, out.height);
  if (original > options.maxTextureSize) {  // a header stb_image could not read alone
    const int w = out.width, h = out.height;
    while (std::max(out.width, out.height) > options.maxTextureSize)
      takePixels(out, halved(out.rgba.data(), out.width, out.height));
    warnings.push_back(fmt::format(
        "{} is {} x {} pixels; baked and previewed at {} x {} (LoadOptions::maxTextureSize {})",
        what, w, h, out.width, out.height, options.maxTextureSize));
  }
  budget.charge(out.rgba.size(), what);
  return true;
}

}  // namespace lightbake

// Textures within the memory budget: sized from their headers before they are decoded, and
// halved until they fit LoadOptions::maxTextureSize.
#include <algorithm>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include <lightbake/memory.h>

#include "core/image.h"
#include "io/import_internal.h"

namespace lightbake {

namespace {

// stb_image refuses a side past 2^24; a texture this large in pixels (16384^2) is past what
// any real-time engine loads, so one declaring more is refused before it is decoded.
constexpr std::uint64_t kMaxTexturePixels = std::uint64_t(1) << 28;

}  // namespace

bool decodeTexture(const std::uint8_t* bytes, std::size_t size, const std::string& what,
                   const LoadOptions& options, MemoryBudget& budget, Image& out, std::string& why,
                   std::vector<std::string>& warnings) {
  int width = 0, height = 0;
  std::string headerProblem;
  // A header that cannot be read is the end of it: decoding it anyway would decode pixels that
  // no budget has been charged for.
  if (!readImageSize(bytes, size, width, height, headerProblem)) {
    why = headerProblem;
    return false;
  }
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
  if (!decodeImage(bytes, size, out, why, options.maxTextureSize)) return false;
  if (out.width != width || out.height != height)  // halved
    warnings.push_back(fmt::format(
        "{} is {} x {} pixels; baked and previewed at {} x {} (LoadOptions::maxTextureSize {})",
        what, width, height, out.width, out.height, options.maxTextureSize));
  budget.charge(out.rgba.size(), what);
  return true;
}

}  // namespace lightbake

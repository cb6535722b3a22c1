// PackOptions: what pages they allow, checked once for every entry point of the stage.
#include <algorithm>

#include <fmt/format.h>

#include <lightbake/error.h>
#include <lightbake/pack.h>

#include "pack/pack_internal.h"

namespace lightbake {

namespace {

// Page sides pack accepts, in texels: at least 8, and at most 16384, which keeps a tested
// shape's row offsets in 16 bits (see packing::Shape::Test).
constexpr int kSmallestMaxSize = 8;
constexpr int kLargestMaxSize = 16384;
// A page side must exceed this many paddings: with the padding under a quarter of the page, a
// grown footprint (the chart and twice the padding) always leaves a page room, and the tested
// shape's offsets stay in 16 bits.
constexpr int kPaddingsPerPageSide = 4;

int largestPow2AtMost(int n) {
  int p = 1;
  while (p * 2 <= n) p *= 2;
  return p;
}

}  // namespace

int pageSide(const PackOptions& options) {
  return options.pow2 ? largestPow2AtMost(options.maxSize) : options.maxSize;
}

int minimumMaxSize(int padding, bool pow2) {
  const int least = std::max(kSmallestMaxSize, kPaddingsPerPageSide * std::max(0, padding) + 1);
  if (!pow2) return least;
  int side = kSmallestMaxSize;
  while (side < least) side *= 2;
  return side;
}

void checkPackOptions(const PackOptions& options, std::vector<std::string>* warnings) {
  if (options.maxSize < kSmallestMaxSize || options.maxSize > kLargestMaxSize)
    throw OptionsError("PackOptions::maxSize",
                       fmt::format("PackOptions::maxSize {} is out of range ({} to {} texels)",
                                   options.maxSize, kSmallestMaxSize, kLargestMaxSize));
  const int pageSize = pageSide(options);
  if (warnings && pageSize != options.maxSize)
    warnings->push_back(
        fmt::format("PackOptions::maxSize {} is not a power of two: pages are at most {} texels "
                    "(PackOptions::pow2 false keeps {})",
                    options.maxSize, pageSize, options.maxSize));
  if (options.padding < 0 || kPaddingsPerPageSide * options.padding >= pageSize) {
    const int least = minimumMaxSize(options.padding, options.pow2);
    const std::string raise = least <= kLargestMaxSize
                                  ? fmt::format("use PackOptions::maxSize {} or more, or ", least)
                                  : std::string();
    throw OptionsError(
        "PackOptions::padding",
        fmt::format("PackOptions::padding {} does not fit pages of {} texels (a page side must "
                    "exceed 4 x padding): {}PackOptions::padding {} or less",
                    options.padding, pageSize, raise, (pageSize - 1) / kPaddingsPerPageSide));
  }
  if (!(options.maxAspect >= 1.0f) || options.maxAspect > static_cast<float>(kLargestMaxSize))
    throw OptionsError("PackOptions::maxAspect",
                       fmt::format("PackOptions::maxAspect {:g} is out of range (1 to {})",
                                   options.maxAspect, kLargestMaxSize));
  if (options.maxPages < 1)
    throw OptionsError("PackOptions::maxPages",
                       fmt::format("PackOptions::maxPages {} is below 1", options.maxPages));
}

}  // namespace lightbake

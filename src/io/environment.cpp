// Sky images: an equirectangular Radiance RGBE file (Ward, "Real Pixels", Graphics Gems II, 1991),
// checked record by record before stb_image decodes it, and looked up by direction.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include <fmt/format.h>
#include <stb_image.h>

#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/scene.h>

#include "core/file_util.h"
#include "core/math.h"

namespace lightbake {
namespace {

// Far beyond any sky a bake needs (16384 x 8192), and below stb_image's own limit (W x H x 12
// bytes of floats under 2^31), so that what passes here stb decodes.
constexpr std::int64_t kMaxSide = 32768;
constexpr std::int64_t kMaxPixels = std::int64_t(1) << 27;
constexpr std::string_view kFormatLine = "FORMAT=32-bit_rle_rgbe";
// The largest radiance a sky pixel may have: above it the sampler's sums over the image (up to
// kMaxPixels) would leave float's range.
constexpr float kMaxRadiance = 1e30f;

// Parses "-Y H +X W" (rows top down, pixels left to right), the one layout stb_image reads.
bool parseResolution(std::string_view line, std::int64_t& height, std::int64_t& width) {
  auto number = [&](std::int64_t& out) {
    out = 0;
    std::size_t digits = 0;
    while (digits < line.size() && line[digits] >= '0' && line[digits] <= '9') {
      out = std::min(out * 10 + (line[digits] - '0'), kMaxSide + 1);  // capped: no overflow
      ++digits;
    }
    line.remove_prefix(digits);
    return digits > 0;
  };
  auto skip = [&](std::string_view token) {
    if (line.substr(0, token.size()) != token) return false;
    line.remove_prefix(token.size());
    return true;
  };
  if (!skip("-Y ") || !number(height)) return false;
  while (skip(" ")) {
  }
  if (!skip("+X ") || !number(width)) return false;
  while (skip(" ")) {
  }
  return line.empty();
}

// Checks that `bytes` are a whole Radiance file before stb_image sees them, and returns them as
// stb_image wants them (with a FORMAT line). stb reads past the end of its input as zeros, so a
// truncated run-length record makes it loop forever, and it allocates W x H pixels before it
// reads a row; here every record is walked with bounds checks and nothing is allocated, so a
// short file declaring a huge image fails at once.
std::vector<std::uint8_t> checkedRadiance(std::vector<std::uint8_t> bytes,
                                          const std::string& file) {
  const std::size_t end = bytes.size();
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), end);
  std::size_t at = 0;
  // One header line without its '\n'; false when the file ends first.
  auto nextLine = [&](std::string_view& line) {
    const std::size_t newline = text.find('\n', at);
    if (newline == std::string_view::npos) return false;
    line = text.substr(at, newline - at);
    at = newline + 1;
    // stb ends the header at a line that starts with NUL; here it would not, so refuse those.
    if (line.find('\0') != std::string_view::npos)
      throw Error(
          fmt::format("{}: truncated/corrupt Radiance HDR (a NUL byte in its header)", file));
    return true;
  };
  auto corrupt = [&](const std::string& what) {
    return Error(fmt::format("{}: truncated/corrupt Radiance HDR ({})", file, what));
  };

  if (text.substr(0, 11) == "#?RADIANCE\n")
    at = 11;
  else if (text.substr(0, 7) == "#?RGBE\n")
    at = 7;
  else
    throw Error(fmt::format(
        "{}: not a Radiance HDR file (it does not start with a #?RADIANCE or #?RGBE line)", file));
  std::string_view line;
  const std::size_t afterSignature = at;
  bool hasFormat = false;
  for (;;) {
    if (!nextLine(line)) throw corrupt("the header has no end (no empty line)");
    if (line.empty()) break;
    if (line.substr(0, 7) == "FORMAT=") {
      if (line != kFormatLine)
        throw Error(
            fmt::format("{}: Radiance HDR {} is not supported (only {})", file, line, kFormatLine));
      hasFormat = true;
    }
  }
  if (!nextLine(line)) throw corrupt("no resolution line after the header");
  std::int64_t height = 0, width = 0;
  if (!parseResolution(line, height, width))
    throw Error(fmt::format(
        "{}: Radiance HDR resolution line \"{}\" is not supported (only \"-Y H +X W\": rows top "
        "down, pixels left to right)",
        file, line.substr(0, 80)));
  if (width < 1 || height < 1 || width > kMaxSide || height > kMaxSide ||
      width * height > kMaxPixels) {
    auto side = [](std::int64_t n) {
      return n > kMaxSide ? fmt::format("over {}", kMaxSide) : std::to_string(n);
    };
    throw Error(
        fmt::format("{}: Radiance HDR declares {} x {} pixels; a sky takes at least 1 x 1, at "
                    "most {} a side and {} pixels in all",
                    file, side(width), side(height), kMaxSide, kMaxPixels));
  }

  // Scanlines: flat RGBE, or (8 <= W < 32768, as stb reads them) run-length records: 2, 2, W
  // high, W low, then per channel runs (128 + n: n copies of the next byte) and literals (n:
  // n bytes). A file whose first row is not such a record is flat throughout.
  const std::size_t dataStart = at;
  auto flat = [&](std::size_t from) {
    const auto need = static_cast<std::uint64_t>(width * height * 4);
    if (end - from < need)
      throw corrupt(
          fmt::format("{} x {} flat RGBE pixels need {} bytes, the file has {} after "
                      "its header",
                      width, height, need, end - dataStart));
  };
  const bool runLengthWidth = width >= 8 && width < 32768;
  for (std::int64_t row = 0; runLengthWidth && row < height; ++row) {
    if (end - at < 4) throw corrupt(fmt::format("the file ends at row {} of {}", row, height));
    if (bytes[at] != 2 || bytes[at + 1] != 2 || (bytes[at + 2] & 0x80)) {
      if (row > 0)
        throw corrupt(
            fmt::format("row {} is not a run-length record like the rows before it", row));
      flat(at);
      break;
    }
    const int declared = bytes[at + 2] << 8 | bytes[at + 3];
    if (declared != width)
      throw corrupt(
          fmt::format("row {} holds {} pixels, the image is {} wide", row, declared, width));
    at += 4;
    for (int channel = 0; channel < 4; ++channel)
      for (std::int64_t x = 0; x < width;) {
        if (at == end) throw corrupt(fmt::format("the file ends in row {} of {}", row, height));
        const int count = bytes[at++];
        const std::int64_t n = count > 128 ? count - 128 : count;
        // A literal of 0 never advances: stb would loop forever on it.
        if (n == 0 || n > width - x)
          throw corrupt(
              fmt::format("row {} has a record of {} pixels where {} remain", row, n, width - x));
        const std::size_t size = count > 128 ? 1 : static_cast<std::size_t>(n);
        if (end - at < size)
          throw corrupt(fmt::format("the file ends in row {} of {}", row, height));
        at += size;
        x += n;
      }
  }
  if (!runLengthWidth) flat(dataStart);

  // Radiance readers take a file without a FORMAT line as RGBE; stb refuses it, so it gets one.
  if (!hasFormat) {
    const std::string format = std::string(kFormatLine) + "\n";
    bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(afterSignature), format.begin(),
                 format.end());
  }
  return bytes;
}

}  // namespace

EnvironmentMap loadEnvironmentMap(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = checkedRadiance(readFileBytes(path), path.string());
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw Error(
        fmt::format("{}: the sky image is too large ({} bytes)", path.string(), bytes.size()));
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
    // Each channel on its own: a sum of three finite ones can overflow.
    for (int c = 0; c < 3; ++c)
      finite &= pixels[3 * i + c] >= 0 && pixels[3 * i + c] <= kMaxRadiance;
  }
  stbi_image_free(pixels);
  if (!finite)
    throw Error(fmt::format("{}: the sky image has negative, non-finite or huge (over 1e30) values",
                            path.string()));
  return map;
}

glm::vec3 EnvironmentMap::lookup(const glm::vec3& d) const {
  if (width <= 0 || height <= 0) return glm::vec3(0.0f);
  // Equirectangular: u from the azimuth (0.5 looking down -Z), v from the polar angle (0 up).
  const float u = 0.5f + std::atan2(d.x, -d.z) / kTwoPiF;
  const float v = std::acos(std::clamp(d.y, -1.0f, 1.0f)) / kPiF;
  const int x = std::clamp(static_cast<int>(u * static_cast<float>(width)), 0, width - 1);
  const int y = std::clamp(static_cast<int>(v * static_cast<float>(height)), 0, height - 1);
  return radiance[static_cast<std::size_t>(y) * width + x];
}

}  // namespace lightbake

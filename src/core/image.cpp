#include "core/image.h"

#include <cstring>
#include <limits>

#include <stb_image.h>
#include <stb_image_write.h>

#include "core/jpeg_check.h"

namespace lightbake {

bool decodeImage(const std::uint8_t* data, std::size_t size, Image& out, std::string& why) {
  if (size == 0 || size > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    why = size == 0 ? "empty image data" : "image data too large";
    return false;
  }
  if (stbi_is_hdr_from_memory(data, static_cast<int>(size))) {
    why = "a Radiance HDR image, not a colour texture";
    return false;
  }
  if (!jpegHuffmanTablesFit(data, size, why)) return false;
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load_from_memory(data, static_cast<int>(size), &w, &h, &channels, 4);
  if (!pixels) {
    const char* reason = stbi_failure_reason();
    why = reason && *reason ? reason : "truncated or corrupt";
    return false;
  }
  out.width = w;
  out.height = h;
  out.rgba.assign(pixels, pixels + static_cast<std::size_t>(w) * h * 4);
  stbi_image_free(pixels);
  return true;
}

bool isPngOrJpeg(const std::uint8_t* data, std::size_t size) {
  static constexpr std::uint8_t kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static constexpr std::uint8_t kJpeg[] = {0xff, 0xd8, 0xff};
  return (size >= sizeof kPng && std::memcmp(data, kPng, sizeof kPng) == 0) ||
         (size >= sizeof kJpeg && std::memcmp(data, kJpeg, sizeof kJpeg) == 0);
}

std::vector<std::uint8_t> encodePng(int width, int height, int channels,
                                    const std::uint8_t* pixels) {
  std::vector<std::uint8_t> bytes;
  stbi_write_png_to_func(
      [](void* context, void* data, int size) {
        auto* out = static_cast<std::vector<std::uint8_t>*>(context);
        const auto* p = static_cast<const std::uint8_t*>(data);
        out->insert(out->end(), p, p + size);
      },
      &bytes, width, height, channels, pixels, width * channels);
  return bytes;
}

}  // namespace lightbake

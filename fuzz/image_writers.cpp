#include "image_writers.h"

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>

namespace lightbake::fuzz {

namespace {

void append(void* context, void* data, int size) {
  auto* bytes = static_cast<std::vector<std::uint8_t>*>(context);
  bytes->insert(bytes->end(), static_cast<std::uint8_t*>(data),
                static_cast<std::uint8_t*>(data) + size);
}

}  // namespace

std::vector<std::uint8_t> encodeJpeg(int width, int height, int channels,
                                     const std::uint8_t* pixels, int quality) {
  std::vector<std::uint8_t> bytes;
  stbi_write_jpg_to_func(append, &bytes, width, height, channels, pixels, quality);
  return bytes;
}

std::vector<std::uint8_t> encodeBmp(int width, int height, int channels,
                                    const std::uint8_t* pixels) {
  std::vector<std::uint8_t> bytes;
  stbi_write_bmp_to_func(append, &bytes, width, height, channels, pixels);
  return bytes;
}

std::vector<std::uint8_t> encodeTga(int width, int height, int channels,
                                    const std::uint8_t* pixels) {
  std::vector<std::uint8_t> bytes;
  stbi_write_tga_to_func(append, &bytes, width, height, channels, pixels);
  return bytes;
}

}  // namespace lightbake::fuzz

// Image decoding and encoding (stb_image, stb_image_write).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <lightbake/scene.h>

namespace lightbake {

// Decodes PNG/JPEG/... bytes to 8-bit RGBA. Returns false (and sets `why`, never empty) when the
// bytes are not an image stb_image can read, or are a Radiance HDR (not a texture; stb_image
// loops forever on a truncated one).
bool decodeImage(const std::uint8_t* data, std::size_t size, Image& out, std::string& why);

// Whether the bytes start with the PNG or the JPEG signature: the image types glTF 2.0 allows.
bool isPngOrJpeg(const std::uint8_t* data, std::size_t size);

// Encodes 8-bit RGBA (or RGB when channels == 3) as PNG bytes.
std::vector<std::uint8_t> encodePng(int width, int height, int channels,
                                    const std::uint8_t* pixels);

}  // namespace lightbake

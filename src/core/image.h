// Image decoding and encoding (stb_image, stb_image_write).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <lightbake/scene.h>

namespace lightbake {

// Decodes PNG, JPEG, TGA, BMP or GIF bytes to 8-bit RGBA. When `maxSide` is positive and the
// image is larger on a side, it is halved (2 x 2 box filter) until it fits, straight from the
// decoder's pixels (no full-size copy is made). Returns false (and sets `why`, never empty) for
// bytes stb_image cannot read, a Radiance HDR (not a texture; stb_image loops forever on a
// truncated one), the formats whose stb readers are unsafe (PNM, PSD, PIC), and files that
// would make stb_image write out of bounds or allocate what they do not hold (jpeg_check.h, a
// PNG chunk longer than the file).
bool decodeImage(const std::uint8_t* data, std::size_t size, Image& out, std::string& why,
                 int maxSide = 0);

// An image's width and height from its header, after the same checks as decodeImage (which
// stb_image's header readers need too); false (and `why`) where decodeImage would refuse the
// bytes before decoding, or stb_image cannot read the header.
bool readImageSize(const std::uint8_t* data, std::size_t size, int& width, int& height,
                   std::string& why);

// Whether the bytes start with the PNG or the JPEG signature: the image types glTF 2.0 allows.
bool isPngOrJpeg(const std::uint8_t* data, std::size_t size);

// Encodes 8-bit RGBA (or RGB when channels == 3) as PNG bytes.
std::vector<std::uint8_t> encodePng(int width, int height, int channels,
                                    const std::uint8_t* pixels);

}  // namespace lightbake

// Encoders for the fixed files and seeds: JPEG, BMP and TGA bytes of `channels`-channel pixels
// (rows top down). stb_image_write's own copy, compiled without the shift check: its JPEG
// encoder left-shifts negative values (stb_image_write.h, stbiw__jpg_calcBits), which lightbake
// never runs (it writes PNG only) but the seeds need.
#pragma once

#include <cstdint>
#include <vector>

namespace lightbake::fuzz {

std::vector<std::uint8_t> encodeJpeg(int width, int height, int channels,
                                     const std::uint8_t* pixels, int quality);
std::vector<std::uint8_t> encodeBmp(int width, int height, int channels,
                                    const std::uint8_t* pixels);
std::vector<std::uint8_t> encodeTga(int width, int height, int channels,
                                    const std::uint8_t* pixels);

}  // namespace lightbake::fuzz

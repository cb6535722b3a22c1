#include "core/image.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include <stb_image.h>
#include <stb_image_write.h>

#include "core/jpeg_check.h"

namespace lightbake {

namespace {

// `rgba` (width x height) halved with a 2 x 2 box filter; an odd last row or column is averaged
// over what it has.
void halve(const std::uint8_t* rgba, int width, int height, Image& out) {
  const int w = std::max(1, width / 2), h = std::max(1, height / 2);
  std::vector<std::uint8_t> half(static_cast<std::size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 4; ++c) {
        int sum = 0, count = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int sx = 2 * x + dx, sy = 2 * y + dy;
            if (sx >= width || sy >= height) continue;
            sum += rgba[(static_cast<std::size_t>(sy) * width + sx) * 4 + c];
            ++count;
          }
        half[(static_cast<std::size_t>(y) * w + x) * 4 + c] =
            static_cast<std::uint8_t>((sum + count / 2) / count);
      }
  out.width = w;
  out.height = h;
  out.rgba = std::move(half);
}

std::uint32_t bigEndian32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | p[3];
}

// stb_image grows its buffer for a PNG's image data to each chunk's declared length before it
// reads the chunk, so a 100-byte file declaring a 2 GiB chunk takes 2 GiB: every chunk up to
// IEND must lie inside the bytes.
bool pngChunksFit(const std::uint8_t* data, std::size_t size, std::string& why) {
  std::size_t at = 8;
  while (at + 8 <= size) {
    const std::uint64_t length = bigEndian32(data + at);
    if (length > size - at - 8 || size - at - 8 - length < 4) {
      why = fmt::format("truncated PNG: a chunk at byte {} declares {} bytes, past the end", at,
                        length);
      return false;
    }
    if (std::memcmp(data + at + 4, "IEND", 4) == 0) return true;
    at += 12 + length;
  }
  why = "truncated PNG: no IEND chunk";
  return false;
}

// stb_image's PNM, PSD and PIC readers are not meant for untrusted files (the PNM header reader
// overflows an int on a long number), and no texture pipeline uses them.
bool refusedFormat(const std::uint8_t* data, std::size_t size, std::string& why) {
  const bool pnm = size >= 2 && data[0] == 'P' && data[1] >= '1' && data[1] <= '7';
  const bool psd = size >= 4 && std::memcmp(data, "8BPS", 4) == 0;
  const bool pic =
      size >= 4 && data[0] == 0x53 && data[1] == 0x80 && data[2] == 0xF6 && data[3] == 0x34;
  if (!pnm && !psd && !pic) return false;
  why = fmt::format("a {} image; textures are PNG, JPEG, TGA, BMP or GIF", pnm   ? "PNM"
                                                                           : psd ? "Photoshop"
                                                                                 : "Softimage PIC");
  return true;
}

// A TGA as stbi__tga_test takes it (TGA has no signature; stb_image tries it after every other
// format, none of which passes this test) whose data cannot hold its declared pixels: stb_image
// reads zeros past the end, so a 42-byte RLE file declaring 53 Mpixel decodes (1 s, 270 MB) to a
// black image. An RLE packet holds at most 128 pixels in 1 + bytes-per-pixel bytes.
bool tgaDataFits(const std::uint8_t* data, std::size_t size, std::string& why) {
  if (size < 18) return true;  // stb_image's test reads zeros there; the decode fails on its own
  const int colormapType = data[1], imageType = data[2], bits = data[16];
  const bool colormapped = colormapType == 1;
  if (colormapType > 1) return true;
  if (colormapped ? imageType != 1 && imageType != 9
                  : imageType != 2 && imageType != 3 && imageType != 10 && imageType != 11)
    return true;
  const int entryBits = data[7];
  const std::uint64_t width = data[12] | data[13] << 8, height = data[14] | data[15] << 8;
  if (width < 1 || height < 1) return true;
  if (bits != 8 && bits != 15 && bits != 16 && bits != 24 && bits != 32) return true;
  const std::uint64_t pixels = width * height, bytesPerPixel = (bits + 7) / 8;
  const bool rle = imageType >= 9;
  std::uint64_t need = 18 + data[0];
  if (colormapped)
    need += static_cast<std::uint64_t>(data[5] | data[6] << 8) * ((entryBits + 7) / 8);
  need += rle ? (pixels + 127) / 128 * (1 + bytesPerPixel) : pixels * bytesPerPixel;
  if (size >= need) return true;
  why = fmt::format("truncated TGA: {} x {} pixels need at least {} bytes, the data has {}", width,
                    height, need, size);
  return false;
}

// What must hold before stb_image sees the bytes at all, even for their size alone (its JPEG
// header reader builds the Huffman tables).
bool safeForStb(const std::uint8_t* data, std::size_t size, std::string& why) {
  if (size == 0 || size > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    why = size == 0 ? "empty image data" : "image data too large";
    return false;
  }
  if (stbi_is_hdr_from_memory(data, static_cast<int>(size))) {
    why = "a Radiance HDR image, not a colour texture";
    return false;
  }
  if (refusedFormat(data, size, why)) return false;
  if (!jpegHuffmanTablesFit(data, size, why)) return false;
  if (!tgaDataFits(data, size, why)) return false;
  static constexpr std::uint8_t kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return size < sizeof kPng || std::memcmp(data, kPng, sizeof kPng) != 0 ||
         pngChunksFit(data, size, why);
}

}  // namespace

bool readImageSize(const std::uint8_t* data, std::size_t size, int& width, int& height,
                   std::string& why) {
  if (!safeForStb(data, size, why)) return false;
  int channels = 0;
  if (stbi_info_from_memory(data, static_cast<int>(size), &width, &height, &channels)) {
    // stb_image's BMP header reader gives a top-down image's height as negative; its decoder
    // makes that many rows.
    if (width < 0 && width > std::numeric_limits<int>::min()) width = -width;
    if (height < 0 && height > std::numeric_limits<int>::min()) height = -height;
    if (width > 0 && height > 0) return true;
    why = fmt::format("an image of {} x {} pixels", width, height);
    return false;
  }
  const char* reason = stbi_failure_reason();
  why = reason && *reason ? reason : "not an image stb_image reads";
  return false;
}

bool decodeImage(const std::uint8_t* data, std::size_t size, Image& out, std::string& why,
                 int maxSide) {
  if (!safeForStb(data, size, why)) return false;
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load_from_memory(data, static_cast<int>(size), &w, &h, &channels, 4);
  if (!pixels) {
    const char* reason = stbi_failure_reason();
    why = reason && *reason ? reason : "truncated or corrupt";
    return false;
  }
  // stb_image's BMP reader hands back an image of height 0 for a header that says 0.
  if (w <= 0 || h <= 0) {
    stbi_image_free(pixels);
    why = fmt::format("an image of {} x {} pixels", w, h);
    return false;
  }
  if (maxSide > 0 && std::max(w, h) > maxSide) {
    // Halved straight from stb's pixels: no full-size copy.
    halve(pixels, w, h, out);
    stbi_image_free(pixels);
    while (std::max(out.width, out.height) > maxSide) {
      const std::vector<std::uint8_t> previous = std::move(out.rgba);
      halve(previous.data(), out.width, out.height, out);
    }
    return true;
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

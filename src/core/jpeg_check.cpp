#include "core/jpeg_check.h"

namespace lightbake {

bool jpegHuffmanTablesFit(const std::uint8_t* data, std::size_t size, std::string& why) {
  if (size == 0 || data[0] != 0xFF) return true;  // not a JPEG to stb_image
  auto byte = [&](std::size_t at) -> int { return at < size ? data[at] : 0; };
  constexpr int kMaxSymbols = 256;  // stbi__huffman::values
  for (std::size_t marker = 0; marker + 1 < size; ++marker) {
    if (data[marker] != 0xFF || data[marker + 1] != 0xC4) continue;
    // As stb_image's DHT case: a 2-byte length, then tables of a class/slot byte, 16 counts and
    // as many symbols as the counts add up to, while the length lasts.
    std::size_t at = marker + 2;
    long remaining = (byte(at) << 8 | byte(at + 1)) - 2;
    at += 2;
    while (remaining > 0 && at < size) {
      int symbols = 0;
      for (int i = 0; i < 16; ++i) symbols += byte(at + 1 + static_cast<std::size_t>(i));
      if (symbols > kMaxSymbols) {
        why = "a JPEG Huffman table of " + std::to_string(symbols) + " symbols (at most " +
              std::to_string(kMaxSymbols) + ")";
        return false;
      }
      at += 17 + static_cast<std::size_t>(symbols);
      remaining -= 17 + symbols;
    }
  }
  return true;
}

}  // namespace lightbake

#include "pack/bitmap.h"

namespace lightbake::packing {

// Only the set bits are visited, a word at a time: footprints are sparse at their corners.
Bitmap rotated(const Bitmap& b) {
  Bitmap r(b.height, b.width);
  for (int y = 0; y < b.height; ++y) {
    const std::uint64_t* row = b.row(y);
    const std::uint64_t bit = std::uint64_t(1) << (y & 63);
    const int word = y >> 6;
    for (int k = 0; k < b.words; ++k)
      for (std::uint64_t w = row[k]; w; w &= w - 1) {
        const int x = 64 * k + __builtin_ctzll(w);
        r.row(b.width - 1 - x)[word] |= bit;
      }
  }
  return r;
}

}  // namespace lightbake::packing

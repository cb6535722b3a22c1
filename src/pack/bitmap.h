// A bitmap of texels in rows of 64-bit words, and the bit scans the packer runs over it: a
// chart's footprint and a page's occupancy are both such bitmaps.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace lightbake::packing {

// Bit x & 63 of word x >> 6 of row y is texel (x, y); bits past the width are 0.
struct Bitmap {
  int width = 0, height = 0, words = 0;
  std::vector<std::uint64_t> bits;

  Bitmap() = default;
  Bitmap(int w, int h) : width(w), height(h), words((w + 63) / 64) {
    bits.assign(static_cast<std::size_t>(words) * h, 0);
  }
  std::uint64_t* row(int y) { return &bits[static_cast<std::size_t>(y) * words]; }
  const std::uint64_t* row(int y) const { return &bits[static_cast<std::size_t>(y) * words]; }
  bool get(int x, int y) const { return (row(y)[x >> 6] >> (x & 63)) & 1u; }
  void set(int x, int y) { row(y)[x >> 6] |= std::uint64_t(1) << (x & 63); }
  // Sets bits x0 to x1 - 1 of row y.
  void set(int x0, int x1, int y) {
    std::uint64_t* r = row(y);
    for (int k = x0 >> 6; k <= (x1 - 1) >> 6; ++k) {
      const int a = std::max(x0 - 64 * k, 0), b = std::min(x1 - 64 * k, 64);
      r[k] |= (b == 64 ? ~0ull : (std::uint64_t(1) << b) - 1) & (~0ull << a);
    }
  }
};

// (x, y) -> (y, width - 1 - x): a quarter turn, matching ChartPlacement::rotated.
Bitmap rotated(const Bitmap& b);

// The first and last set bit of row y; (-1, -1) when it has none.
inline glm::ivec2 rowSpan(const Bitmap& b, int y) {
  const std::uint64_t* row = b.row(y);
  int first = -1, last = -1;
  for (int k = 0; k < b.words && first < 0; ++k)
    if (row[k]) first = 64 * k + __builtin_ctzll(row[k]);
  for (int k = b.words - 1; k >= 0 && last < 0; --k)
    if (row[k]) last = 64 * k + 63 - __builtin_clzll(row[k]);
  return glm::ivec2(first, last);
}

// The first set (or clear, when `value` is false) bit of row y at or after `from`; `width` if
// none.
inline int nextBit(const Bitmap& b, int y, int from, bool value) {
  const std::uint64_t* row = b.row(y);
  for (int k = from >> 6; k < b.words; ++k) {
    std::uint64_t word = value ? row[k] : ~row[k];
    if (k == (from >> 6)) word &= ~0ull << (from & 63);
    if (word) return std::min(b.width, 64 * k + __builtin_ctzll(word));
  }
  return b.width;
}

// The last set bit before `before` in row `y`; -1 if none.
inline int previousSetBit(const Bitmap& b, int y, int before) {
  if (before <= 0) return -1;
  const std::uint64_t* row = b.row(y);
  int k = (before - 1) >> 6;
  std::uint64_t word = row[k] & (~0ull >> (63 - ((before - 1) & 63)));
  for (;;) {
    if (word) return 64 * k + 63 - __builtin_clzll(word);
    if (--k < 0) return -1;
    word = row[k];
  }
}

// The 64 bits of row y of `b` from column `start` on; columns outside the bitmap read 0.
inline std::uint64_t bitmapBits(const Bitmap& b, int y, int start) {
  if (start <= -64 || start >= b.width) return 0;
  if (start < 0) return bitmapBits(b, y, 0) << -start;
  const std::uint64_t* row = b.row(y);
  const int w = start >> 6, s = start & 63;
  const std::uint64_t next = w + 1 < b.words ? row[w + 1] : 0;
  return (row[w] >> s) | ((next << 1) << (63 - s));
}

// The 64 bits of the word array `m` from bit i on (i >= 0; the word after i's must exist).
inline std::uint64_t bitsAt(const std::uint64_t* m, int i) {
  const int w = i >> 6, s = i & 63;
  return (m[w] >> s) | ((m[w + 1] << 1) << (63 - s));
}

// The first set bit of `bits` at or after `from`, or `end` (a multiple of 64) if none.
inline int nextSetBit(const std::uint64_t* bits, int from, int end) {
  for (int k = from >> 6; 64 * k < end; ++k) {
    std::uint64_t word = bits[k];
    if (k == (from >> 6)) word &= ~0ull << (from & 63);
    if (word) return 64 * k + __builtin_ctzll(word);
  }
  return end;
}

}  // namespace lightbake::packing

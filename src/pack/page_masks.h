// What a page knows of its free texels: the occupancy bitmap, and per row the run-mask table
// that lets a search test a row of a chart at 64 columns at once.
//
// A page keeps, per row, masks of the columns where 2^k free texels start, for k = minLevel to
// kTopLevel: a run of L texels, 2^k <= L < 2^(k+1), starts at i exactly when runs of 2^k start
// at i and at i + L - 2^k, so one mask word answers "does a free run of L start here" for 64
// columns. This is the sparse-table idea of range-minimum queries (Bender and Farach-Colton,
// "The LCA Problem Revisited", LATIN 2000) turned on bit rows.
#pragma once

#include <algorithm>
#include <cstdint>
#include <new>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "core/huge_pages.h"
#include "pack/bitmap.h"

namespace lightbake::packing {

// Longer runs take more reads of the top level; it stops at 2^8 = 256 texels so that the masks
// of a page cost kTopLevel + 1 times its bitmap, whatever its size.
constexpr int kTopLevel = 8;
// The lowest level a page may keep: 2^6 = 64 texels, the longest run whose level-k word comes
// from two words of the bitmap (see updateMasks).
constexpr int kLowestKeptLevelCap = 6;

// A LargeBufferAllocator whose resize leaves the words unwritten: the run masks are written
// once, by emptyPage, not zeroed first.
template <typename T>
struct UnwrittenAllocator : LargeBufferAllocator<T> {
  template <typename U>
  struct rebind {
    using other = UnwrittenAllocator<U>;
  };
  UnwrittenAllocator() = default;
  template <typename U>
  UnwrittenAllocator(const UnwrittenAllocator<U>&) {}
  template <typename U>
  void construct(U* p) {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

// The level whose mask tests runs of `length` (at least 1).
inline int levelOf(int length) {
  return std::min(kTopLevel, 31 - __builtin_clz(static_cast<unsigned>(length)));
}

struct PageMasks {
  Bitmap occupied;
  long long freeCells = 0;
  // Counts the footprints occupied: what a search learnt at one count holds while it stays.
  std::uint64_t version = 0;
  // A grown footprint may hang over the page's sides by the padding: the rows kept below run
  // from -padding to height + padding, those past the page all free, and a row's columns from
  // -padding to width + padding.
  int margin = 0;  // the padding
  // Per row: the longest run of free texels.
  std::vector<int> longestFreeRun;
  // Per row and level k (minLevel to levels - 1), the run mask: bit i says the 2^k texels from
  // column i - padding on are free. Bits from span on are 0, and each mask ends in zero words,
  // so a 64-bit read at any bit a search asks for needs no bounds check. Grown rows are at
  // least 2 x padding + 1 long, so no search asks for a level below theirs (up to
  // kLowestKeptLevelCap: that level's words come from two words of the bitmap).
  int span = 0;      // width + 2 x padding
  int minLevel = 0;  // levelOf(2 x padding + 1), at most kLowestKeptLevelCap
  int levels = 0;    // levelOf(span) + 1
  int words = 0;     // words holding the span
  int stride = 0;    // words per mask
  int rows = 0;      // rows kept: height + 2 x padding
  // [level][row][word]: megabytes for a large page, all written when the page opens.
  std::vector<std::uint64_t, UnwrittenAllocator<std::uint64_t>> runMasks;
  // Per row and level: bit b says the mask has a set bit in its words [b, b + 1) << groupShift
  // (at most 64 groups). An AND per row of a shape rules out most rows, and the x outside its
  // groups, before a mask word is read.
  int groupShift = 0;
  std::vector<std::uint64_t> summary;  // [level][row]

  // Row y (from -padding on) of level k.
  std::size_t rowIndex(int y, int k) const {
    return static_cast<std::size_t>(k - minLevel) * rows + static_cast<std::size_t>(y + margin);
  }
  std::uint64_t* mask(int y, int k) { return &runMasks[rowIndex(y, k) * stride]; }
  const std::uint64_t* mask(int y, int k) const { return &runMasks[rowIndex(y, k) * stride]; }
  std::uint64_t& summaryOf(int y, int k) { return summary[rowIndex(y, k)]; }
  std::uint64_t summaryOf(int y, int k) const { return summary[rowIndex(y, k)]; }
  int& longestAt(int y) { return longestFreeRun[static_cast<std::size_t>(y + margin)]; }
  int longestAt(int y) const { return longestFreeRun[static_cast<std::size_t>(y + margin)]; }
};

// A w x h page with nothing on it, for charts `padding` apart.
PageMasks emptyPage(int w, int h, int padding);

// Marks `footprint` occupied at `at` and updates its rows' masks and longest runs. The
// footprint grown by the padding must meet nothing there (what a search guarantees).
void occupy(PageMasks& page, const Bitmap& footprint, glm::ivec2 at, int padding);

}  // namespace lightbake::packing

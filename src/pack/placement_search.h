// The placement search: the lowest, then leftmost, position on a page where a shape's grown
// footprint meets no chart, found a row at a time with the page's run masks (page_masks.h).
// Rows where the largest rectangle inside the shape cannot fit are passed over without a test
// of the shape; which rows those are is remembered per rectangle size, per page, in a
// rectangle cache, as occupancy only grows.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>

#include "pack/page_masks.h"
#include "pack/shape.h"

namespace lightbake::packing {

// Per rectangle size asked for on one page: its tested shape and the rows where it may fit.
class RectangleCache {
 public:
  struct Rectangle {
    int width = 0, height = 0;
    Shape shape;
    // Bit y is set unless a search found that no such rectangle (grown by the padding) fits
    // at row y, which stays so as occupancy only grows.
    std::vector<std::uint64_t> rows;
    // The word of x where it fitted last, -1 before: tried first, as a hole that holds it
    // mostly does so over several rows. There, at row lastRow and page version lastVersion,
    // lastBits are x where it fitted: while the page is unchanged, a row near it needs only the
    // page rows the two do not share.
    int lastWord = -1, lastRow = 0;
    std::uint64_t lastBits = 0, lastVersion = ~0ull;
    // Per word of x: the rows deadFrom to deadTo (none while deadFrom > deadTo) at which none of
    // its x holds the rectangle. A search that found the word empty at row c, its rows from grown
    // row r up having no free run where it needs them, rules out the word at c to c + r: those
    // page rows lie under the same grown rows of each. Occupancy only grows, so that stays so.
    std::vector<int> deadFrom, deadTo;
  };

  // The rectangle of w x h on a page `pageHeight` rows high, made on first use: its rows
  // start as those of every rectangle it contains (where it fits, they do).
  Rectangle& of(int w, int h, int padding, int pageHeight);

 private:
  // Keyed by width << 32 | height.
  std::unordered_map<std::uint64_t, Rectangle> rectangles_;
  // The same, in the order made, with their sizes at hand for the scan of those a new one
  // contains.
  struct Ref {
    int width, height;
    const Rectangle* rect;
  };
  std::vector<Ref> list_;
};

// A page being filled: what it holds and what its searches have learnt.
struct Page {
  PageMasks masks;
  RectangleCache rectangles;
};

// The rows a search tries: from row `from` on and, when `core` is given, only the rows y whose
// y + coreRow may hold that rectangle (inside the shape, it has to fit where the shape does).
struct CandidateRows {
  int from = 0;
  RectangleCache::Rectangle* core = nullptr;
  int coreRow = 0;
};

// The search for the lowest-then-leftmost position where a shape's grown footprint meets
// nothing in a page, a row at a time, so that a caller can interleave two of them (the two
// orientations of a chart). Rows where its core rectangle does not fit are passed over a word
// of rows at a time, and cleared from the rectangle's rows once found so.
class PlacementSearch {
 public:
  PlacementSearch(const PageMasks& page, const Shape& shape, int padding,
                  const CandidateRows& candidates);
  // The row it tests next; past the last row that can hold the shape once there is none.
  int row() const { return y_; }
  bool exhausted() const { return y_ + shape_.footprint.height > page_.occupied.height; }
  // Tests row(): true when the shape fits there, at `at`.
  bool test(glm::ivec2& at);

  // How many of a shape's tests, at most, narrow the groups of x before its row is tested 64 x
  // at a time: 16 took zdm2's pack 1.06x and the ship's 1.11x faster than all of them, 24 1.05x
  // and 1.08x, 8 0.99x and 1.08x.
  static constexpr int kFilterTests = 16;
  // One of those tests as the search reads it at row y: its page row's longest run at
  // longestFreeRun[y + longestAt] and summary at summary[y + summaryAt], and the groups of x
  // its run's start shifts the summary by (q, and one more when it straddles them).
  struct Filter {
    int longestAt, summaryAt;
    std::int16_t row, need;
    std::uint8_t q;
    bool straddles;
  };

 private:
  // Moves to the next row where the core rectangle may fit.
  void seek();

  const PageMasks& page_;
  const Shape& shape_;
  int padding_;
  CandidateRows candidates_;
  int y_;
  Filter filters_[kFilterTests];
  int filterCount_ = 0;
};

}  // namespace lightbake::packing

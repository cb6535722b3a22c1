// Atlas packing: a bitmap packer over conservative chart footprints. Charts go largest first to
// the lowest, then leftmost, place where their footprint grown by the padding meets no other
// chart, so small charts fill the gaps that large ones leave.
#include <lightbake/pack.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <thread>
#include <unordered_map>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <fmt/format.h>

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <lightbake/error.h>

#include "geometry/coverage.h"

namespace lightbake {

namespace {

// Allocates large blocks (a page's masks: megabytes, all written at once) already backed by
// memory: on Linux, mapped with MAP_POPULATE, so the kernel provides every 4 KiB page in one
// call instead of one fault each as they are first written (a fault can cost 10 us in a virtual
// machine: more than the placement of a small chart).
template <typename T>
struct PopulatedAllocator {
  using value_type = T;
  static constexpr std::size_t kLarge = std::size_t(1) << 20;
  PopulatedAllocator() = default;
  template <typename U>
  PopulatedAllocator(const PopulatedAllocator<U>&) {}
  T* allocate(std::size_t n) {
#if defined(__linux__)
    if (n * sizeof(T) >= kLarge) {
      void* p = mmap(nullptr, n * sizeof(T), PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
      return static_cast<T*>(p);
    }
#endif
    return std::allocator<T>().allocate(n);
  }
  void deallocate(T* p, std::size_t n) {
#if defined(__linux__)
    if (n * sizeof(T) >= kLarge) {
      munmap(p, n * sizeof(T));
      return;
    }
#endif
    std::allocator<T>().deallocate(p, n);
  }
  template <typename U>
  bool operator==(const PopulatedAllocator<U>&) const {
    return true;
  }
  template <typename U>
  bool operator!=(const PopulatedAllocator<U>&) const {
    return false;
  }
};

// A bitmap of rows of 64-bit words.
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

// A chart ready to place: its footprint and its tested shape, the footprint grown by the
// padding with each row filled from its first to its last texel: per row of that, how long it
// is (0 for an empty row).
struct Shape {
  Bitmap footprint;
  std::vector<int> requiredRun;
  // The grown rows with a run, in the order a search tests them, each with its run's start,
  // length and levelOf(length). 16 bits hold them (pages are at most 16384 texels wide, the
  // padding under a quarter of that) and keep the shapes of many charts small.
  struct Test {
    std::int16_t row, start, need, level;
  };
  std::vector<Test> tests;
  int cells = 0;
  // Cells of the footprint grown by half the padding (rounded down): grown so, no two charts
  // overlap, so a page (widened by that much on each side) holds charts only if it has room
  // for the sum of these.
  long long halfGrownCells = 0;
  // The largest rectangle (before growing by the padding) whose grown form lies inside the tested
  // shape, and the row of the tested shape where that grown form starts; rectWidth 0 when none.
  // Wherever the shape goes at row y, that rectangle fits at row y + rectRow.
  int rectWidth = 0, rectHeight = 0, rectRow = 0;
};

// A page keeps, per row, masks of the columns where 2^k free texels start, for k = 0 to
// kTopLevel: a run of L texels, 2^k <= L < 2^(k+1), starts at i exactly when runs of 2^k start
// at i and at i + L - 2^k, so one mask tests a row of a shape at 64 columns at once. Longer runs
// take more reads of the top level; it stops at 256 so that the masks of a page cost kTopLevel + 1
// times its bitmap, whatever its size.
constexpr int kTopLevel = 8;

// The level whose mask tests runs of `length` (at least 1).
int levelOf(int length) {
  return std::min(kTopLevel, 31 - __builtin_clz(static_cast<unsigned>(length)));
}

// The rows with a run, in the order a search tests them: the middle one, the first and the
// last, then the midpoints between those tested, breadth first. Rows next to each other lie over
// nearly the same free texels, so one that fails where its neighbour passed is rare; rows far
// apart rule out an x (or a row of the page) after fewer tests.
std::vector<Shape::Test> testsOf(const std::vector<int>& solidStart,
                                 const std::vector<int>& requiredRun) {
  std::vector<int> rows;
  std::vector<Shape::Test> order;
  rows.reserve(requiredRun.size());
  for (std::size_t r = 0; r < requiredRun.size(); ++r)
    if (requiredRun[r] > 0) rows.push_back(static_cast<int>(r));
  const int n = static_cast<int>(rows.size());
  if (n == 0) return order;
  order.reserve(rows.size());
  std::vector<std::uint8_t> taken(rows.size(), 0);
  auto take = [&](int i) {
    if (taken[static_cast<std::size_t>(i)]) return;
    taken[static_cast<std::size_t>(i)] = 1;
    const int r = rows[static_cast<std::size_t>(i)];
    const int need = requiredRun[static_cast<std::size_t>(r)];
    order.push_back(Shape::Test{static_cast<std::int16_t>(r),
                                static_cast<std::int16_t>(solidStart[static_cast<std::size_t>(r)]),
                                static_cast<std::int16_t>(need),
                                static_cast<std::int16_t>(levelOf(need))});
  };
  take(n / 2);
  take(0);
  take(n - 1);
  std::vector<std::pair<int, int>> spans{{0, n / 2}, {n / 2, n - 1}};
  for (std::size_t k = 0; k < spans.size(); ++k) {
    const auto [a, b] = spans[k];
    if (b - a < 2) continue;
    const int m = (a + b) / 2;
    take(m);
    spans.emplace_back(a, m);
    spans.emplace_back(m, b);
  }
  return order;
}

// ORs into `row` (of `words` words) itself shifted by 1 to `d` bits towards higher x: each
// set bit grows d to the right.
void growRight(std::uint64_t* row, int words, int d) {
  for (int span = 1; span < d + 1;) {
    const int step = std::min(span, d + 1 - span), ws = step >> 6, bs = step & 63;
    // High words first: every source word is read before it is changed.
    for (int k = words - 1; k >= ws; --k) {
      std::uint64_t shifted = row[k - ws] << bs;
      if (bs && k - ws - 1 >= 0) shifted |= row[k - ws - 1] >> (64 - bs);
      row[k] |= shifted;
    }
    span += step;
  }
}

// The first and last set bit of row y; (-1, -1) when it has none.
glm::ivec2 rowSpan(const Bitmap& b, int y) {
  const std::uint64_t* row = b.row(y);
  int first = -1, last = -1;
  for (int k = 0; k < b.words && first < 0; ++k)
    if (row[k]) first = 64 * k + __builtin_ctzll(row[k]);
  for (int k = b.words - 1; k >= 0 && last < 0; --k)
    if (row[k]) last = 64 * k + 63 - __builtin_clzll(row[k]);
  return glm::ivec2(first, last);
}

Shape makeShape(Bitmap footprintIn, int padding) {
  Shape s;
  s.footprint = std::move(footprintIn);
  const Bitmap& footprint = s.footprint;
  const int fh = footprint.height, h = footprint.height + 2 * padding;
  for (std::uint64_t word : footprint.bits) s.cells += __builtin_popcountll(word);
  {
    const int k = padding / 2;
    Bitmap half(footprint.width + 2 * k, footprint.height + 2 * k);
    std::vector<std::uint64_t> grown(static_cast<std::size_t>(half.words));
    for (int y = 0; y < fh; ++y) {
      std::fill(grown.begin(), grown.end(), 0);
      std::copy(footprint.row(y), footprint.row(y) + footprint.words, grown.begin());
      growRight(grown.data(), half.words, 2 * k);
      for (int d = 0; d <= 2 * k; ++d) {
        std::uint64_t* dst = half.row(y + d);
        for (int j = 0; j < half.words; ++j) dst[j] |= grown[static_cast<std::size_t>(j)];
      }
    }
    for (std::uint64_t word : half.bits) s.halfGrownCells += __builtin_popcountll(word);
  }
  // The tested shape has its rows filled from first to last texel: a placement then never
  // threads a chart through another's concavity (a small loss), but every row is one solid run,
  // which lets the search jump past whole occupied runs. Occupancy stays the exact footprint.
  // Row y of the footprint grown by the padding holds footprint rows y - 2 padding to y, each
  // grown 2 padding to the right.
  std::vector<glm::ivec2> spans(static_cast<std::size_t>(fh));
  for (int y = 0; y < fh; ++y) spans[static_cast<std::size_t>(y)] = rowSpan(footprint, y);
  std::vector<int> solidStart(static_cast<std::size_t>(h), -1);
  s.requiredRun.assign(h, 0);
  for (int y = 0; y < h; ++y) {
    int first = INT_MAX, last = -1;
    for (int src = std::max(0, y - 2 * padding); src <= std::min(fh - 1, y); ++src) {
      const glm::ivec2 span = spans[static_cast<std::size_t>(src)];
      if (span.x < 0) continue;
      first = std::min(first, span.x);
      last = std::max(last, span.y + 2 * padding);
    }
    if (last < 0) continue;
    solidStart[static_cast<std::size_t>(y)] = first;
    s.requiredRun[y] = last - first + 1;
  }
  // Row spans [a, b] of the tested shape give rectangles as wide as their rows' common part.
  {
    const int minSide = 2 * padding + 1;
    long long bestArea = 0;
    for (int a = 0; a < h; ++a) {
      int lo = INT_MIN, hi = INT_MAX;
      for (int b = a; b < h && s.requiredRun[b] > 0; ++b) {
        lo = std::max(lo, solidStart[static_cast<std::size_t>(b)]);
        hi = std::min(hi, solidStart[static_cast<std::size_t>(b)] + s.requiredRun[b]);
        if (hi - lo < minSide) break;
        // Rows further down only narrow it: stop once even the full height left cannot beat
        // the best (which keeps long strips linear rather than quadratic).
        if (static_cast<long long>(hi - lo - 2 * padding) * (h - a - 2 * padding) <= bestArea)
          break;
        if (b - a + 1 < minSide) continue;
        const long long area =
            static_cast<long long>(hi - lo - 2 * padding) * (b - a + 1 - 2 * padding);
        if (area > bestArea) {
          bestArea = area;
          s.rectWidth = hi - lo - 2 * padding;
          s.rectHeight = b - a + 1 - 2 * padding;
          s.rectRow = a;
        }
      }
    }
  }
  s.tests = testsOf(solidStart, s.requiredRun);
  return s;
}

Bitmap rotated(const Bitmap& b) {
  // (x, y) -> (y, width - 1 - x): a quarter turn, matching ChartPlacement::rotated.
  Bitmap r(b.height, b.width);
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x)
      if (b.get(x, y)) r.set(y, b.width - 1 - x);
  return r;
}

struct Page {
  Bitmap occupied;
  long long freeCells = 0;
  // A grown footprint may hang over the page's sides by the padding: the rows kept below run
  // from -padding to height + padding, those past the page all free, and a row's columns from
  // -padding to width + padding.
  int margin = 0;  // the padding
  // Per row: the longest run of free texels.
  std::vector<int> longestFreeRun;
  // Per rectangle size (width << 32 | height) asked for so far: its tested shape and the rows
  // where it may fit, bit y set unless a search found that no such rectangle (grown by the
  // padding) fits at row y, which stays so as occupancy only grows.
  struct Rectangle {
    int width = 0, height = 0;
    Shape shape;
    std::vector<std::uint64_t> rows;
    // The word of x where it fitted last, -1 before: tried first, as a hole that holds it
    // mostly does so over several rows.
    int lastWord = -1;
  };
  std::unordered_map<std::uint64_t, Rectangle> rectangles;
  // The same, in the order made, with their sizes at hand for the scan of those a new one
  // contains.
  struct RectangleRef {
    int width, height;
    const Rectangle* rect;
  };
  std::vector<RectangleRef> rectangleList;
  // Per row and level k (minLevel to levels - 1), the run mask: bit i says the 2^k texels from
  // column i - padding on are free. Bits from span on are 0, and each mask ends in zero words,
  // so a 64-bit read at any bit a search asks for needs no bounds check. Grown rows are at
  // least 2 x padding + 1 long, so no search asks for a level below theirs (up to 6: that
  // level's words come from two words of the bitmap).
  int span = 0;      // width + 2 x padding
  int minLevel = 0;  // levelOf(2 x padding + 1), at most 6
  int levels = 0;    // levelOf(span) + 1
  int words = 0;     // words holding the span
  int stride = 0;    // words per mask
  int rows = 0;      // rows kept: height + 2 x padding
  std::vector<std::uint64_t, PopulatedAllocator<std::uint64_t>> runMasks;  // [level][row][word]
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

Page emptyPage(int w, int h, int padding) {
  Page page;
  page.occupied = Bitmap(w, h);
  page.freeCells = static_cast<long long>(w) * h;
  page.margin = padding;
  page.span = w + 2 * padding;
  page.rows = h + 2 * padding;
  page.longestFreeRun.assign(static_cast<std::size_t>(page.rows), page.span);
  page.levels = levelOf(page.span) + 1;
  page.minLevel = std::min({6, levelOf(2 * padding + 1), page.levels - 1});
  page.words = (page.span + 63) / 64;
  page.stride = page.words + 2;
  while (((page.words - 1) >> page.groupShift) >= 64) ++page.groupShift;
  // Every row starts as the first: at level k, the bits i with i + 2^k <= span.
  const std::size_t kept = static_cast<std::size_t>(page.levels - page.minLevel);
  std::vector<std::uint64_t> masks(kept * page.stride, 0);
  std::vector<std::uint64_t> sums(kept, 0);
  for (int k = page.minLevel; k < page.levels; ++k) {
    const std::size_t at = static_cast<std::size_t>(k - page.minLevel);
    std::uint64_t* m = &masks[at * page.stride];
    const int n = page.span - (1 << k) + 1;
    for (int j = 0; 64 * j < n; ++j) {
      m[j] = n - 64 * j >= 64 ? ~0ull : (std::uint64_t(1) << (n - 64 * j)) - 1;
      sums[at] |= std::uint64_t(1) << (j >> page.groupShift);
    }
  }
  page.runMasks.reserve(masks.size() * page.rows);
  page.summary.reserve(sums.size() * page.rows);
  for (std::size_t k = 0; k < kept; ++k)
    for (int y = 0; y < page.rows; ++y) {
      page.runMasks.insert(page.runMasks.end(), masks.begin() + k * page.stride,
                           masks.begin() + (k + 1) * page.stride);
      page.summary.push_back(sums[k]);
    }
  return page;
}

// The 64 bits of `m` from bit i on (i >= 0; the word after i's must exist).
inline std::uint64_t bitsAt(const std::uint64_t* m, int i) {
  const int w = i >> 6, s = i & 63;
  return (m[w] >> s) | ((m[w + 1] << 1) << (63 - s));
}

// Bit b says the test's run fits from mask bit i + b of `m`, a mask of its level.
inline std::uint64_t runsFrom(const std::uint64_t* m, const Shape::Test& test, int i) {
  const int step = 1 << test.level, tail = test.need - step;
  std::uint64_t bits = bitsAt(m, i + tail);
  for (int d = 0; d < tail; d += step) bits &= bitsAt(m, i + d);
  return bits;
}

// The first set (or clear, when `value` is false) bit at or after `from`; `width` if none.
int nextBit(const Bitmap& b, int y, int from, bool value) {
  const std::uint64_t* row = b.row(y);
  for (int k = from >> 6; k < b.words; ++k) {
    std::uint64_t word = value ? row[k] : ~row[k];
    if (k == (from >> 6)) word &= ~0ull << (from & 63);
    if (word) return std::min(b.width, 64 * k + __builtin_ctzll(word));
  }
  return b.width;
}

// The x range of a shape `width` wide on `page`: the words of x in [0, page width - width], the
// last one cut to the x in range, and their groups.
struct XRange {
  int words;
  std::uint64_t lastWord, groups;
  XRange(const Page& page, int width) {
    const int lastX = page.occupied.width - width;
    words = (lastX >> 6) + 1;
    lastWord = (lastX & 63) == 63 ? ~0ull : (std::uint64_t(2) << (lastX & 63)) - 1;
    const int lastGroup = (words - 1) >> page.groupShift;
    groups = lastGroup == 63 ? ~0ull : (std::uint64_t(2) << lastGroup) - 1;
  }
};

// The leftmost x in `groups` where `shape`'s grown footprint at row y meets nothing in `page`,
// or -1: 64 x at a time, in order, every row's run has to start a free run as long.
int firstFit(const Page& page, const Shape& shape, int padding, int y, const XRange& range,
             std::uint64_t groups) {
  const Shape::Test* tests = shape.tests.data();
  const int testCount = static_cast<int>(shape.tests.size());
  const int top = y - padding;  // the page row under grown row 0
  const std::uint64_t* masks = page.runMasks.data();
  const std::size_t stride = static_cast<std::size_t>(page.stride);
  for (; groups; groups &= groups - 1) {
    const int g = __builtin_ctzll(groups);
    for (int j = g << page.groupShift, end = std::min(range.words, (g + 1) << page.groupShift);
         j < end; ++j) {
      std::uint64_t fits = j + 1 == range.words ? range.lastWord : ~0ull;
      for (int t = 0; t < testCount && fits; ++t) {
        const Shape::Test& test = tests[t];
        fits &= runsFrom(masks + page.rowIndex(top + test.row, test.level) * stride, test,
                         64 * j + test.start);
      }
      if (fits) return 64 * j + __builtin_ctzll(fits);
    }
  }
  return -1;
}

// The leftmost x where `shape`'s grown footprint at row y meets nothing in `page`, or -1. `next`
// is then the next row worth testing: y + 1, or further when a page row under the footprint has
// no free run as long as the footprint's row there needs.
int fitInRow(const Page& page, const Shape& shape, int padding, int y, int& next) {
  const Shape::Test* tests = shape.tests.data();
  const int testCount = static_cast<int>(shape.tests.size());
  const XRange range(page, shape.footprint.width);
  const int groupShift = page.groupShift;
  const int top = y - padding;  // the page row under grown row 0
  next = y + 1;
  // Per row, in test order: a page row whose longest free run is too short rules out this y
  // (below); else the groups where x may lie. Grown row r (one solid run: makeShape fills
  // them) lies over mask bits from x + start on, so x lies in the mask's groups shifted back
  // by that many words' groups, or one more when that is not a whole number of groups.
  std::uint64_t groups = range.groups;
  for (int t = 0; t < testCount && groups; ++t) {
    const Shape::Test& test = tests[t];
    const int py = top + test.row;
    if (page.longestAt(py) < test.need) {
      // That page row also rules out every higher y that puts a row needing as much over it:
      // skip to the first y that lands a row needing no more (or none) on it, as Boyer-Moore
      // skips on a mismatch. The highest short row skips furthest.
      int r = static_cast<int>(shape.requiredRun.size()) - 1;
      while (r > test.row && page.longestAt(top + r) >= shape.requiredRun[r]) --r;
      const int run = page.longestAt(top + r);
      int below = r - 1;
      while (below >= 0 && shape.requiredRun[below] > run) --below;
      next = y + r - below;
      return -1;
    }
    const std::uint64_t sum = page.summaryOf(py, test.level);
    const int q = (test.start >> 6) >> groupShift;
    const bool straddles = (test.start & ((64 << groupShift) - 1)) != 0 && q < 63;
    groups &= (sum >> q) | (straddles ? sum >> (q + 1) : 0);
  }
  return firstFit(page, shape, padding, y, range, groups);
}

// Whether the grown rectangle of `rect` (a rectangle's tested shape: every row the same run,
// from its start) fits somewhere at row c of `page`. When not, `next` is the first row where it
// may. Its rows are taken from the top down, for each x until one of them has no long enough
// free run starting there: that x is ruled out by a band of page rows from that row up, and so
// for every rectangle from row c to the one whose top row is the band's lowest. Groups of x
// whose rows have no such start at all, or page rows too short for any x, go first.
bool rectangleFits(const Page& page, const Shape& rect, int padding, int c, int& next,
                   int& lastWord) {
  const int rows = static_cast<int>(rect.requiredRun.size());
  const Shape::Test& test = rect.tests[0];
  const XRange range(page, rect.footprint.width);
  const int top = c - padding;
  const std::uint64_t* masks = page.runMasks.data();
  const std::size_t stride = static_cast<std::size_t>(page.stride);
  // The x of word j where the rectangle fits.
  auto fitsIn = [&](int j, int& r) {
    std::uint64_t fits = j + 1 == range.words ? range.lastWord : ~0ull;
    for (r = rows - 1; r >= 0 && fits; --r)
      fits &= runsFrom(masks + page.rowIndex(top + r, test.level) * stride, test, 64 * j);
    ++r;
    return fits;
  };
  int r;
  if (lastWord >= 0 && fitsIn(lastWord, r)) return true;
  // The lowest grown row that rules out some x so far: every x is ruled out by it or a row
  // above it.
  int lowest = rows;
  std::uint64_t groups = range.groups;
  for (int r = rows - 1; r >= 0 && groups; --r) {
    const std::uint64_t left =
        page.longestAt(top + r) < test.need ? 0 : groups & page.summaryOf(top + r, test.level);
    if (left != groups) lowest = r;
    groups = left;
  }
  for (; groups; groups &= groups - 1) {
    const int g = __builtin_ctzll(groups);
    for (int j = g << page.groupShift, end = std::min(range.words, (g + 1) << page.groupShift);
         j < end; ++j) {
      if (fitsIn(j, r)) {
        lastWord = j;
        return true;
      }
      lowest = std::min(lowest, r);
    }
  }
  next = c + lowest + 1;
  return false;
}

// The first set bit of `bits` at or after `from`, or `end` (a multiple of 64) if none.
int nextSetBit(const std::uint64_t* bits, int from, int end) {
  for (int k = from >> 6; 64 * k < end; ++k) {
    std::uint64_t word = bits[k];
    if (k == (from >> 6)) word &= ~0ull << (from & 63);
    if (word) return 64 * k + __builtin_ctzll(word);
  }
  return end;
}

// Where a shape goes: from row `from` on, and, when `core` is given, only at rows y whose
// y + coreRow may hold that rectangle (inside the shape, it has to fit where the shape does).
struct Floor {
  int from = 0;
  Page::Rectangle* core = nullptr;
  int coreRow = 0;
};

// The search for the lowest-then-leftmost position where a shape's grown footprint meets
// nothing in a page, a row at a time. Rows where its core rectangle does not fit are passed
// over a word of rows at a time, and cleared from the rectangle's rows once found so.
class Search {
 public:
  Search(const Page& page, const Shape& shape, int padding, const Floor& floor)
      : page_(page), shape_(shape), padding_(padding), floor_(floor), y_(std::max(0, floor.from)) {
    const Bitmap& occ = page.occupied;
    if (shape.footprint.width > occ.width || shape.footprint.height > occ.height ||
        shape.cells > page.freeCells)
      y_ = occ.height;
    seek();
  }
  // The row it tests next; past the last row that can hold the shape once there is none.
  int row() const { return y_; }
  bool exhausted() const { return y_ + shape_.footprint.height > page_.occupied.height; }
  // Tests row(): true when the shape fits there, at `at`.
  bool test(glm::ivec2& at) {
    int next = y_ + 1;
    if (floor_.core) {
      const int c = y_ + floor_.coreRow;
      int after;
      if (!rectangleFits(page_, floor_.core->shape, padding_, c, after, floor_.core->lastWord)) {
        // No such rectangle fits at rows c to after - 1.
        std::uint64_t* rows = floor_.core->rows.data();
        for (int k = c; k < std::min(after, page_.occupied.height); ++k)
          rows[k >> 6] &= ~(std::uint64_t(1) << (k & 63));
        y_ = next;
        seek();
        return false;
      }
    }
    const int x = fitInRow(page_, shape_, padding_, y_, next);
    if (x >= 0) {
      at = glm::ivec2(x, y_);
      return true;
    }
    y_ = next;
    seek();
    return false;
  }

 private:
  // Moves to the next row where the core rectangle may fit.
  void seek() {
    if (!floor_.core || exhausted()) return;
    const int words = (page_.occupied.height + 63) / 64;
    y_ = nextSetBit(floor_.core->rows.data(), y_ + floor_.coreRow, 64 * words) - floor_.coreRow;
  }

  const Page& page_;
  const Shape& shape_;
  int padding_;
  Floor floor_;
  int y_;
};

// A solid w x h rectangle's tested shape, for searches only (its footprint holds no bits, as it
// is never placed).
Shape rectangleShape(int w, int h, int padding) {
  Shape s;
  s.footprint.width = w;
  s.footprint.height = h;
  s.cells = w * h;
  s.requiredRun.assign(static_cast<std::size_t>(h + 2 * padding), w + 2 * padding);
  s.tests = testsOf(std::vector<int>(s.requiredRun.size(), 0), s.requiredRun);
  return s;
}

// The rectangle of w x h of `page`, made on first use: its rows start as those of every
// rectangle it contains (where it fits, they do).
Page::Rectangle& rectangleOf(Page& page, int w, int h, int padding) {
  const std::uint64_t key = static_cast<std::uint64_t>(w) << 32 | static_cast<std::uint32_t>(h);
  auto [it, fresh] = page.rectangles.try_emplace(key);
  Page::Rectangle& rect = it->second;
  if (!fresh) return rect;
  rect.width = w;
  rect.height = h;
  rect.shape = rectangleShape(w, h, padding);
  const int words = (page.occupied.height + 63) / 64, last = page.occupied.height - h;
  // Rows 0 to height - h.
  std::vector<std::uint64_t>& rows = rect.rows;
  rows.resize(static_cast<std::size_t>(words));
  for (int k = 0; k < words; ++k)
    rows[static_cast<std::size_t>(k)] = 64 * k > last ? 0
                                        : last - 64 * k >= 63
                                            ? ~0ull
                                            : (std::uint64_t(2) << (last - 64 * k)) - 1;
  for (const Page::RectangleRef& other : page.rectangleList)
    if (other.width <= w && other.height <= h)
      for (int k = 0; k < words; ++k)
        rows[static_cast<std::size_t>(k)] &= other.rect->rows[static_cast<std::size_t>(k)];
  page.rectangleList.push_back(Page::RectangleRef{w, h, &rect});
  return rect;
}

// The last set bit before `before` in row `y`; -1 if none.
int previousSetBit(const Bitmap& b, int y, int before) {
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
std::uint64_t bitmapBits(const Bitmap& b, int y, int start) {
  if (start <= -64 || start >= b.width) return 0;
  if (start < 0) return bitmapBits(b, y, 0) << -start;
  const std::uint64_t* row = b.row(y);
  const int w = start >> 6, s = start & 63;
  const std::uint64_t next = w + 1 < b.words ? row[w + 1] : 0;
  return (row[w] >> s) | ((next << 1) << (63 - s));
}

// Word j of row y's free texels, bit i for column 64 j + i - padding: columns past the sides
// by up to the padding count as free, those past the span do not.
std::uint64_t freeWord(const Page& page, int y, int j) {
  std::uint64_t word = ~bitmapBits(page.occupied, y, 64 * j - page.margin);
  const int left = page.span - 64 * j;
  return left >= 64 ? word : left > 0 ? word & ((std::uint64_t(1) << left) - 1) : 0;
}

// The longest run of free texels of row y.
int longestRun(const Page& page, int y) {
  int longest = 0, start = -1;  // where the run under way started; -1 between runs
  for (int j = 0; j < page.words; ++j) {
    const std::uint64_t word = freeWord(page, y, j);
    for (int b = 0; b < 64;) {
      const std::uint64_t ahead = (start < 0 ? word : ~word) >> b;
      if (!ahead) break;
      b += __builtin_ctzll(ahead);
      if (start < 0) {
        start = 64 * j + b;
      } else {
        longest = std::max(longest, 64 * j + b - start);
        start = -1;
      }
    }
  }
  return start < 0 ? longest : std::max(longest, 64 * page.words - start);
}

// Recomputes row y's run masks once the texels of columns [first, last] are taken: the lowest
// level kept from the bitmap, each level above from the one below, over the bits whose runs
// reach into those columns. A level that did not change leaves those above it as they were.
void updateMasks(Page& page, int y, int first, int last, int padding) {
  const int lo = first + padding, hi = last + padding;
  for (int k = page.minLevel; k < page.levels; ++k) {
    std::uint64_t* m = page.mask(y, k);
    // Bits past span - 2^k are 0 at this level and stay so.
    const int j0 = std::max(0, lo - (1 << k) + 1) >> 6,
              j1 = std::min(hi, page.span - (1 << k)) >> 6;
    bool changed = false;
    for (int j = j0; j <= j1; ++j) {
      std::uint64_t word;
      if (k == page.minLevel) {
        // Free bits 64 j to 64 j + 127 (2^k - 1 <= 63 past the word are needed), halved in
        // reach k times.
        unsigned __int128 run =
            freeWord(page, y, j) | static_cast<unsigned __int128>(freeWord(page, y, j + 1)) << 64;
        for (int step = 1; step < (1 << k); step *= 2) run &= run >> step;
        word = static_cast<std::uint64_t>(run);
      } else {
        const std::uint64_t* below = page.mask(y, k - 1);
        word = below[j] & bitsAt(below, 64 * j + (1 << (k - 1)));
      }
      changed |= word != m[j];
      m[j] = word;
    }
    if (!changed) break;
    std::uint64_t& sum = page.summaryOf(y, k);
    for (int g = j0 >> page.groupShift; g <= j1 >> page.groupShift; ++g) {
      std::uint64_t any = 0;
      for (int j = g << page.groupShift, end = std::min(page.words, (g + 1) << page.groupShift);
           j < end; ++j)
        any |= m[j];
      const std::uint64_t bit = std::uint64_t(1) << g;
      sum = any ? sum | bit : sum & ~bit;
    }
  }
}

// Marks the footprint occupied and updates its rows' masks and longest runs. A placement's
// grown footprint met nothing, so each of its rows lay inside one free run: a row's longest run
// changes only when that one was it.
void occupy(Page& page, const Bitmap& footprint, glm::ivec2 at, int padding) {
  const int width = page.occupied.width;
  for (int y = 0; y < footprint.height; ++y) {
    const int py = at.y + y;
    const glm::ivec2 span = rowSpan(footprint, y);
    if (span.x < 0) continue;
    const int first = at.x + span.x, last = at.x + span.y;
    // The row's words shifted to at.x, a word at a time.
    std::uint64_t* dst = page.occupied.row(py);
    const std::uint64_t* src = footprint.row(y);
    const int shift = at.x & 63, base = at.x >> 6;
    for (int k = 0; k < footprint.words; ++k) {
      if (!src[k]) continue;
      page.freeCells -= __builtin_popcountll(src[k]);
      dst[base + k] |= src[k] << shift;
      if (shift && base + k + 1 < page.occupied.words) dst[base + k + 1] |= src[k] >> (64 - shift);
    }
    updateMasks(page, py, first, last, padding);
    const int a0 = previousSetBit(page.occupied, py, first) + 1;
    const int b0 = last + 1 < width ? nextBit(page.occupied, py, last + 1, true) : width;
    const int oldRun = (b0 == width ? width + padding : b0) - (a0 == 0 ? -padding : a0);
    int& longest = page.longestAt(py);
    if (oldRun >= longest) longest = longestRun(page, py);
  }
}

// ---------------------------------------------------------------------------------------------
// Chart preparation.

double cross2(const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

std::vector<glm::dvec2> convexHull(std::vector<glm::dvec2> p) {
  std::sort(p.begin(), p.end(), [](const glm::dvec2& a, const glm::dvec2& b) {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<glm::dvec2> hull(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross2(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross2(hull[k - 2], hull[k - 1], p[i - 1]) <= 0) --k;
    hull[k++] = p[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

// Turns the chart to its minimum-area bounding rectangle (rotating calipers over the hull),
// when that saves more than 1% over the rectangle it has, then moves it to whole-texel
// coordinates just above the origin.
void orient(Chart& chart, float quantaPerTexel) {
  std::vector<glm::dvec2> points(chart.uvs.begin(), chart.uvs.end());
  const std::vector<glm::dvec2> hull = convexHull(points);
  auto boxArea = [&](const glm::dvec2& axis) {
    const glm::dvec2 normal(-axis.y, axis.x);
    double lo0 = INFINITY, hi0 = -INFINITY, lo1 = INFINITY, hi1 = -INFINITY;
    for (const glm::dvec2& p : hull) {
      lo0 = std::min(lo0, glm::dot(p, axis));
      hi0 = std::max(hi0, glm::dot(p, axis));
      lo1 = std::min(lo1, glm::dot(p, normal));
      hi1 = std::max(hi1, glm::dot(p, normal));
    }
    return (hi0 - lo0) * (hi1 - lo1);
  };
  const double current = boxArea(glm::dvec2(1, 0));
  double best = current;
  glm::dvec2 bestAxis(1, 0);
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const glm::dvec2 edge = hull[(i + 1) % hull.size()] - hull[i];
    const double len = glm::length(edge);
    if (!(len > 0)) continue;
    const double area = boxArea(edge / len);
    if (area < best) {
      best = area;
      bestAxis = edge / len;
    }
  }
  if (best < 0.99 * current) {
    const glm::dvec2 normal(-bestAxis.y, bestAxis.x);
    for (glm::vec2& p : chart.uvs) {
      const glm::dvec2 q(p);
      p = glm::vec2(glm::dot(q, bestAxis), glm::dot(q, normal));
    }
  }
  glm::vec2 lo(INFINITY);
  for (const glm::vec2& p : chart.uvs) lo = glm::min(lo, p);
  const glm::vec2 shift = glm::floor(lo);
  // Multiples of 2^-24 of the page size: page offset + local UV, and its division by a
  // power-of-two page size, are then exact in float, so the final UVs cover exactly the
  // footprint that was packed, while slivers keep corners as distinct as float UVs allow.
  for (glm::vec2& p : chart.uvs) p = glm::round((p - shift) * quantaPerTexel) / quantaPerTexel;
}

// Footprints and their extents count overlaps down to `eps` (footprintEps of the page size), so
// that they hold what the final UVs cover after rounding.
// Extents beyond 2^30 texels (no page is near that) count as 2^30: the int conversion of a
// larger float is undefined, and gave 1 texel to charts of 2^31 texels and more.
glm::ivec2 extentOf(const Chart& chart, double eps) {
  glm::vec2 hi(0.0f);
  for (const glm::vec2& p : chart.uvs) hi = glm::max(hi, p);
  auto texels = [&](float extent) {
    return std::max(1, static_cast<int>(std::min(std::ceil(extent - static_cast<float>(eps)),
                                                 static_cast<float>(1 << 30))));
  };
  return glm::ivec2(texels(hi.x), texels(hi.y));
}

Bitmap footprintOf(const Chart& chart, double eps) {
  const glm::ivec2 size = extentOf(chart, eps);
  Bitmap b(size.x, size.y);
  for (std::size_t i = 0; i < chart.triangles.size(); ++i)
    forEachCoveredSpan(
        &chart.uvs[3 * i], size.x, size.y, [&](int y, int x0, int x1) { b.set(x0, x1, y); }, eps);
  return b;
}

// Cuts a chart too large for a page along straight lines (halving its longer side, triangles
// by centroid) until every piece fits; a piece that cannot be cut further (one huge triangle)
// is scaled down to fit, with a warning.
void splitToFit(Chart chart, int limit, double eps, std::vector<Chart>& out,
                std::vector<std::string>& warnings) {
  int bits = 0;
  while ((1 << bits) < limit) ++bits;
  const float quantaPerTexel = std::ldexp(1.0f, 24 - bits);
  std::vector<Chart> work{std::move(chart)};
  while (!work.empty()) {
    Chart c = std::move(work.back());
    work.pop_back();
    orient(c, quantaPerTexel);
    const glm::ivec2 size = extentOf(c, eps);
    if (size.x <= limit && size.y <= limit) {
      out.push_back(std::move(c));
      continue;
    }
    const int axis = size.x >= size.y ? 0 : 1;
    const float cut = std::floor(0.5f * static_cast<float>(axis == 0 ? size.x : size.y));
    Chart halves[2];
    for (Chart& h : halves) {
      h.instance = c.instance;
      h.planar = c.planar;
    }
    for (std::size_t i = 0; i < c.triangles.size(); ++i) {
      const float centre =
          (c.uvs[3 * i][axis] + c.uvs[3 * i + 1][axis] + c.uvs[3 * i + 2][axis]) / 3;
      Chart& h = halves[centre < cut ? 0 : 1];
      h.triangles.push_back(c.triangles[i]);
      h.uvs.insert(h.uvs.end(), c.uvs.begin() + 3 * i, c.uvs.begin() + 3 * i + 3);
    }
    if (halves[0].triangles.empty() || halves[1].triangles.empty()) {
      // From the true extent, not the clamped one, so that one scaling fits it.
      glm::vec2 hi(0.0f);
      for (const glm::vec2& p : c.uvs) hi = glm::max(hi, p);
      const float scale = 0.999f * static_cast<float>(limit) / std::max(hi.x, hi.y);
      for (glm::vec2& p : c.uvs) p *= scale;
      warnings.push_back(
          fmt::format("a triangle too large for a {0}x{0} page was given {1:.3g}x "
                      "fewer texels per metre",
                      limit, 1.0f / scale));
      work.push_back(std::move(c));
      continue;
    }
    work.push_back(std::move(halves[1]));
    work.push_back(std::move(halves[0]));
  }
}

int largestPow2AtMost(int n) {
  int p = 1;
  while (p * 2 <= n) p *= 2;
  return p;
}

}  // namespace

namespace {

struct PagesExceeded {
  std::string message;
};

Atlas packCharts(const Scene& scene, Charts charts, const PackOptions& options);

}  // namespace

namespace {

// Rounded down to three significant digits, so that the density printed is the one tried.
double roundDown3(double density) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(density)) - 2);
  return std::floor(density / magnitude) * magnitude;
}

}  // namespace

Atlas pack(const Scene& scene, Charts charts, const PackOptions& options) {
  const Charts original = charts;
  try {
    return packCharts(scene, std::move(charts), options);
  } catch (const PagesExceeded& e) {
    // Name a density that does fit: estimate from the area (it scales with the square of the
    // density), then lower it until a real packing succeeds.
    double cells = 0.0;
    for (const Chart& c : original.charts)
      for (std::size_t i = 0; i < c.triangles.size(); ++i) {
        const glm::vec2 a = c.uvs[3 * i + 1] - c.uvs[3 * i], b = c.uvs[3 * i + 2] - c.uvs[3 * i];
        cells += 0.5 * std::abs(a.x * b.y - a.y * b.x);
      }
    const double pageSize = pageSide(options);
    double factor = std::min(
        0.95, std::sqrt(0.5 * options.maxPages * pageSize * pageSize / std::max(1.0, cells)));
    const std::string what = fmt::format("{}: {}", scene.sourcePath, e.message);
    for (int attempt = 0; attempt < 24; ++attempt, factor *= 0.85) {
      const double printed = roundDown3(original.texelsPerUnit * factor);
      Charts scaled = original;
      const float scale = static_cast<float>(printed / original.texelsPerUnit);
      for (Chart& c : scaled.charts)
        for (glm::vec2& p : c.uvs) p *= scale;
      scaled.texelsPerUnit = static_cast<float>(printed);
      try {
        packCharts(scene, std::move(scaled), options);
      } catch (const PagesExceeded&) {
        continue;
      }
      throw PagesExceededError(
          fmt::format("{}; {:.3g} texels per unit fits (or raise --max-pages)", what, printed),
          what, static_cast<float>(printed));
    }
    throw PagesExceededError(what + "; lower --texels-per-unit or raise --max-pages", what, 0.0f);
  }
}

int pageSide(const PackOptions& options) {
  return options.pow2 ? largestPow2AtMost(options.maxSize) : options.maxSize;
}

void checkPackOptions(const PackOptions& options, std::vector<std::string>* warnings) {
  if (options.maxSize < 8 || options.maxSize > 16384)
    throw OptionsError("PackOptions::maxSize",
                       fmt::format("PackOptions::maxSize {} is out of range (8 to 16384 texels)",
                                   options.maxSize));
  const int pageSize = pageSide(options);
  if (warnings && pageSize != options.maxSize)
    warnings->push_back(fmt::format(
        "PackOptions::maxSize {} is not a power of two: pages are at most {} texels "
        "(PackOptions::pow2 false keeps {})",
        options.maxSize, pageSize, options.maxSize));
  if (options.padding >= 0 && 4 * options.padding < pageSize) return;
  const int least = minimumMaxSize(options.padding, options.pow2);
  const std::string raise = least <= 16384
                                ? fmt::format("use PackOptions::maxSize {} or more, or ", least)
                                : std::string();
  throw OptionsError(
      "PackOptions::padding",
      fmt::format("PackOptions::padding {} does not fit pages of {} texels (a page side must "
                  "exceed 4 x padding): {}PackOptions::padding {} or less",
                  options.padding, pageSize, raise, (pageSize - 1) / 4));
}

int minimumMaxSize(int padding, bool pow2) {
  const int least = std::max(8, 4 * std::max(0, padding) + 1);
  if (!pow2) return least;
  int side = 8;
  while (side < least) side *= 2;
  return side;
}

float densityThatFits(const Scene& scene, UnwrapOptions unwrapOptions, const PackOptions& options,
                      float from) {
  // Unwrapping at a lower density is not the same charts scaled (charts split and merge
  // differently, each keeps at least a texel), so each try is a full unwrap and pack; a failed
  // pack's own estimate, when lower, says where to try next.
  double density = roundDown3(from);
  for (int attempt = 0; attempt < 12 && density > 0; ++attempt) {
    unwrapOptions.texelsPerUnit = static_cast<float>(density);
    try {
      pack(scene, unwrap(scene, unwrapOptions), options);
      return static_cast<float>(density);
    } catch (const PagesExceededError& e) {
      const double lower = roundDown3(0.9 * density);
      density = e.texelsPerUnit > 0 ? std::min(lower, roundDown3(e.texelsPerUnit)) : lower;
    }
  }
  return 0.0f;
}

Atlas unwrapAndPack(const Scene& scene, const UnwrapOptions& unwrapOptions,
                    const PackOptions& packOptions) {
  Charts charts;
  try {
    charts = unwrap(scene, unwrapOptions);
  } catch (const OptionsError& e) {  // unwrap knows the scene, not its file
    throw OptionsError(e.option, fmt::format("{}: {}", scene.sourcePath, e.what()));
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", scene.sourcePath, e.what()));
  }
  try {
    return pack(scene, std::move(charts), packOptions);
  } catch (const PagesExceededError& e) {
    // pack's density fits these charts scaled, but a rerun unwraps at it anew: name one that
    // fits the way the rerun will make them.
    const float fits = e.texelsPerUnit > 0
                           ? densityThatFits(scene, unwrapOptions, packOptions, e.texelsPerUnit)
                           : 0.0f;
    const std::string advice =
        fits > 0 ? fmt::format("; UnwrapOptions::texelsPerUnit {:.3g} fits (or raise "
                               "PackOptions::maxPages)",
                               fits)
                 : "; lower UnwrapOptions::texelsPerUnit or raise PackOptions::maxPages";
    throw PagesExceededError(e.problem + advice, e.problem, fits);
  }
}

namespace {

Atlas packCharts(const Scene& scene, Charts charts, const PackOptions& options) {
  if (options.maxSize < 8 || options.maxSize > 16384)
    throw Error(fmt::format("max size {} is out of range (8 to 16384 texels)", options.maxSize));
  const int pageSize = pageSide(options);
  // Checked against the page as it will be (a power of two at most maxSize), not maxSize.
  if (options.padding < 0 || options.padding * 4 >= pageSize)
    throw Error(fmt::format(
        "padding {} does not fit pages of {} texels (a page side must exceed 4 x padding): "
        "raise the max size to {} or lower the padding to {}",
        options.padding, pageSize, minimumMaxSize(options.padding, options.pow2),
        std::max(0, (pageSize - 1) / 4)));
  if (options.maxPages < 1) throw Error("max pages must be at least 1");
  // How thin an overlap a footprint leaves out (see footprintEps).
  const double eps = options.pow2 ? kCoverageEps : footprintEps(pageSize);
  Atlas atlas;
  atlas.charts.mode = charts.mode;
  atlas.charts.texelsPerUnit = charts.texelsPerUnit;
  // Each chart on its own, in parallel; the pieces keep the charts' order.
  {
    std::vector<std::vector<Chart>> pieces(charts.charts.size());
    std::vector<std::vector<std::string>> warnings(charts.charts.size());
    tbb::parallel_for(std::size_t(0), charts.charts.size(), [&](std::size_t i) {
      splitToFit(std::move(charts.charts[i]), pageSize, eps, pieces[i], warnings[i]);
    });
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      for (Chart& c : pieces[i]) atlas.charts.charts.push_back(std::move(c));
      for (std::string& w : warnings[i]) atlas.warnings.push_back(std::move(w));
    }
  }
  std::vector<Chart>& all = atlas.charts.charts;
  atlas.charts.chartOfTriangle.assign(scene.triangles.size(), -1);
  for (std::size_t i = 0; i < all.size(); ++i)
    for (std::uint32_t t : all[i].triangles)
      atlas.charts.chartOfTriangle[t] = static_cast<std::int32_t>(i);

  // Longest side first, then area: long charts go down while the page is open, and equal sizes
  // follow each other (they resume one another's search).
  const std::size_t chartCount = all.size();
  std::vector<glm::ivec2> extents(chartCount);
  for (std::size_t i = 0; i < chartCount; ++i) extents[i] = extentOf(all[i], eps);
  std::vector<std::uint32_t> order(chartCount);
  std::iota(order.begin(), order.end(), 0u);
  auto sizeKey = [&](std::uint32_t i) {
    const glm::ivec2 e = extents[i];
    return std::make_tuple(std::max(e.x, e.y), static_cast<long long>(e.x) * e.y);
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return sizeKey(a) > sizeKey(b); });

  // Shapes in both orientations, and a key of the footprint: charts with the same footprint
  // resume where the previous one was placed. They are made in packing order, on another thread
  // while the packing runs, when there is one: made[k] says chart order[k]'s are, by whichever
  // thread took it first.
  std::vector<Shape> shapes[2];
  for (int r = 0; r < (options.rotate ? 2 : 1); ++r) shapes[r].resize(chartCount);
  std::vector<std::uint8_t> symmetric(chartCount, 0);
  std::vector<std::uint64_t> shapeKey(chartCount);
  std::unique_ptr<std::atomic<bool>[]> made(new std::atomic<bool>[chartCount]);
  for (std::size_t k = 0; k < chartCount; ++k) made[k].store(false, std::memory_order_relaxed);
  std::atomic<std::size_t> taken{0};
  auto makeNext = [&] {
    const std::size_t k = taken.fetch_add(1);
    if (k >= chartCount) return false;
    const std::uint32_t i = order[k];
    shapes[0][i] = makeShape(footprintOf(all[i], eps), options.padding);
    const Bitmap& f = shapes[0][i].footprint;
    if (options.rotate) {
      Bitmap turned = rotated(f);
      // A footprint that a quarter turn leaves unchanged has nothing to gain from it.
      if (turned.width == f.width && turned.bits == f.bits) symmetric[i] = 1;
      shapes[1][i] = makeShape(std::move(turned), options.padding);
    }
    std::uint64_t h = 1469598103934665603ull ^ (static_cast<std::uint64_t>(f.width) << 32) ^
                      static_cast<std::uint64_t>(f.height);
    for (std::uint64_t word : f.bits) h = (h ^ word) * 1099511628211ull;
    shapeKey[i] = h;
    made[k].store(true, std::memory_order_release);
    return true;
  };
  auto waitForShapes = [&](std::size_t k) {
    while (!made[k].load(std::memory_order_acquire))
      if (!makeNext()) std::this_thread::yield();
  };
  // Where chart i may go on `page`, per orientation, from `startRow` on: where the largest
  // rectangle inside its shape may fit. Makes the rectangles it needs, so not while searches run.
  auto floorsOn = [&](Page& page, std::uint32_t i, int startRow, Floor floors[2]) {
    const int orientations = options.rotate && !symmetric[i] ? 2 : 1;
    for (int r = 0; r < 2; ++r) {
      floors[r] = Floor{startRow, nullptr, 0};
      if (r >= orientations) continue;
      const Shape& shape = shapes[r][i];
      if (shape.rectWidth > 0)
        floors[r] =
            Floor{startRow, &rectangleOf(page, shape.rectWidth, shape.rectHeight, options.padding),
                  shape.rectRow};
    }
  };
  struct Spot {
    bool found = false;
    glm::ivec2 at{0};
    int rotation = 0;
  };
  // The lowest, then leftmost, place for chart i on `page`, in either orientation (ties:
  // unturned). The two searches take turns a row at a time, the one further behind first (ties:
  // unturned), each up to the row where the other found a place: past it, it could only lose.
  auto searchPage = [&](const Page& page, std::uint32_t i, const Floor floors[2]) {
    const int orientations = options.rotate && !symmetric[i] ? 2 : 1;
    Search searches[2] = {
        Search(page, shapes[0][i], options.padding, floors[0]),
        Search(page, shapes[orientations - 1][i], options.padding, floors[orientations - 1])};
    int bound[2] = {INT_MAX, INT_MAX};
    glm::ivec2 at[2];
    bool found[2] = {false, false};
    for (;;) {
      bool live[2];
      for (int r = 0; r < 2; ++r)
        live[r] = r < orientations && !found[r] && !searches[r].exhausted() &&
                  searches[r].row() <= bound[r];
      if (!live[0] && !live[1]) break;
      const int r = !live[0] ? 1 : !live[1] ? 0 : searches[1].row() < searches[0].row() ? 1 : 0;
      if (searches[r].test(at[r])) {
        found[r] = true;
        bound[1 - r] = at[r].y;
      }
    }
    Spot best;
    for (int r = 0; r < orientations; ++r)
      if (found[r] &&
          (!best.found || at[r].y < best.at.y || (at[r].y == best.at.y && at[r].x < best.at.x)))
        best = Spot{true, at[r], r};
    return best;
  };
  // Charts go in order, each to the first page (from its resume hint on) that has room, where
  // the search of that page puts it; when `waiting`, `which` is `order`, and chart which[k]
  // waits for its shapes. `held`, when given, is the first trial (in order) known to hold
  // everything: trial `self` gives up once an earlier one does, as it could only lose.
  auto packInto = [&](std::vector<Page>& pages, const std::vector<std::uint32_t>& which, int w,
                      int h, bool growPages, bool waiting, std::vector<ChartPlacement>& placed,
                      const std::atomic<std::size_t>* held = nullptr, std::size_t self = 0) {
    std::map<std::uint64_t, std::pair<int, int>> resume;  // shape -> (page, row)
    auto hintOf = [&](std::uint32_t i) {
      auto hint = resume.find(shapeKey[i]);
      return hint != resume.end() ? hint->second : std::pair<int, int>(0, 0);
    };
    auto commit = [&](std::uint32_t i, std::size_t p, const Spot& spot) {
      occupy(pages[p], shapes[spot.rotation][i].footprint, spot.at, options.padding);
      placed[i] = ChartPlacement{static_cast<int>(p), spot.at, spot.rotation == 1};
      // Both orientations were searched below `at.y` on this page and found nothing.
      resume[shapeKey[i]] = {static_cast<int>(p), spot.at.y};
    };
    // Places chart i on page startPage or a later one (from row startRow on the first): false
    // when it fits none that may be had.
    auto placeFrom = [&](std::uint32_t i, std::size_t startPage, int startRow) {
      for (std::size_t p = startPage;; ++p) {
        if (p == pages.size()) {
          if (!growPages && !pages.empty()) return false;
          if (static_cast<int>(pages.size()) >= options.maxPages) return false;
          pages.push_back(emptyPage(w, h, options.padding));
        }
        Floor floors[2];
        floorsOn(pages[p], i, p == startPage ? startRow : 0, floors);
        const Spot spot = searchPage(pages[p], i, floors);
        if (spot.found) {
          commit(i, p, spot);
          return true;
        }
        if (p + 1 == pages.size() && pages[p].freeCells == static_cast<long long>(w) * h)
          return false;  // does not fit an empty page
      }
    };
    for (std::size_t k = 0; k < which.size(); ++k) {
      if (held && held->load(std::memory_order_relaxed) < self) return false;
      if (waiting) waitForShapes(k);
      const std::pair<int, int> hint = hintOf(which[k]);
      if (!placeFrom(which[k], static_cast<std::size_t>(hint.first), hint.second)) return false;
    }
    return true;
  };

  std::vector<Page> pages;
  atlas.placements.assign(all.size(), ChartPlacement{});
  bool packed = false;
  tbb::parallel_invoke(
      [&] {
        while (makeNext()) {
        }
      },
      [&] { packed = packInto(pages, order, pageSize, pageSize, true, true, atlas.placements); });
  if (!packed) {
    throw PagesExceeded{
        fmt::format("the charts need more than {} pages of {}x{} at {} texels per "
                    "unit",
                    options.maxPages, pageSize, pageSize, charts.texelsPerUnit)};
  }
  atlas.pages.assign(pages.size(), PageSize{pageSize, pageSize});

  // The last page shrinks to the smallest size that holds what it got: with --pow2 by cropping
  // it to the power-of-two size that covers its charts, or by packing them again into a smaller
  // power-of-two page when one holds them; otherwise by cropping every page to what it holds.
  const int last = static_cast<int>(pages.size()) - 1;
  if (options.pow2) {
    std::vector<std::uint32_t> mine;
    long long cells = 0;
    for (std::uint32_t i : order)
      if (atlas.placements[i].page == last) {
        mine.push_back(i);
        cells += shapes[0][i].halfGrownCells;
      }
    // Pages no more elongated than 2:1; longer strips pack badly (and cost a trial each).
    glm::ivec2 used(1), crop(1);
    for (std::uint32_t i : mine) {
      const ChartPlacement& pl = atlas.placements[i];
      const Bitmap& f = shapes[pl.rotated ? 1 : 0][i].footprint;
      used = glm::max(used, pl.offset + glm::ivec2(f.width, f.height));
    }
    while (crop.x < used.x) crop.x *= 2;
    while (crop.y < used.y) crop.y *= 2;
    while (crop.x > 2 * crop.y) crop.y *= 2;
    while (crop.y > 2 * crop.x) crop.x *= 2;
    atlas.pages[static_cast<std::size_t>(last)] = PageSize{crop.x, crop.y};
    // Only smaller sizes need a trial; not those without room for the charts grown by half the
    // padding either, as they would only fail.
    const int halfPadding = options.padding / 2;
    std::vector<glm::ivec2> sizes;
    for (int w = 8; w <= pageSize; w *= 2)
      for (int h = 8; h <= pageSize; h *= 2)
        if (static_cast<long long>(w + 2 * halfPadding) * (h + 2 * halfPadding) >= cells &&
            static_cast<long long>(w) * h < static_cast<long long>(crop.x) * crop.y &&
            std::max(w, h) <= 2 * std::min(w, h))
          sizes.emplace_back(w, h);
    std::stable_sort(sizes.begin(), sizes.end(), [](const glm::ivec2& a, const glm::ivec2& b) {
      const long long aa = static_cast<long long>(a.x) * a.y,
                      bb = static_cast<long long>(b.x) * b.y;
      return aa < bb || (aa == bb && std::abs(a.x - a.y) < std::abs(b.x - b.y));
    });
    // Sizes are tried in order, as many at once as there are threads: each thread takes the next
    // size, unless one before it already held everything; the first that holds everything wins,
    // whatever the thread count. A trial gives up once one before it holds everything.
    std::vector<std::vector<ChartPlacement>> placed(sizes.size());
    std::atomic<std::size_t> next{0}, held{sizes.size()};
    auto trials = [&] {
      for (std::size_t k; (k = next.fetch_add(1)) < sizes.size() && k < held.load();) {
        placed[k] = atlas.placements;
        std::vector<Page> trial;
        if (!packInto(trial, mine, sizes[k].x, sizes[k].y, false, false, placed[k], &held, k))
          continue;
        for (std::size_t b = held.load(); k < b && !held.compare_exchange_weak(b, k);) {
        }
      }
    };
    const int threads = std::min(tbb::this_task_arena::max_concurrency(),
                                 static_cast<int>(std::max<std::size_t>(1, sizes.size())));
    tbb::parallel_for(0, threads, [&](int) { trials(); });
    const std::size_t k = held.load();
    if (k < sizes.size()) {
      for (std::uint32_t i : mine) {
        atlas.placements[i] = placed[k][i];
        atlas.placements[i].page = last;
      }
      atlas.pages[static_cast<std::size_t>(last)] = PageSize{sizes[k].x, sizes[k].y};
    }
  } else {
    for (PageSize& page : atlas.pages) page = PageSize{1, 1};
    for (std::size_t i = 0; i < all.size(); ++i) {
      const ChartPlacement& pl = atlas.placements[i];
      const Bitmap& f = shapes[pl.rotated ? 1 : 0][i].footprint;
      PageSize& page = atlas.pages[static_cast<std::size_t>(pl.page)];
      page.width = std::max(page.width, pl.offset.x + f.width);
      page.height = std::max(page.height, pl.offset.y + f.height);
    }
  }

  // Final UVs in [0,1] of each page.
  const std::size_t n = scene.triangles.size();
  atlas.uvs.cornerUVs.assign(3 * n, glm::vec2(0.0f));
  atlas.uvs.trianglePage.assign(n, 0);
  std::vector<std::uint8_t> hasUV(n, 0);
  // Charts have triangles of their own, so in parallel.
  tbb::parallel_for(std::size_t(0), all.size(), [&](std::size_t i) {
    const Chart& c = all[i];
    const ChartPlacement& pl = atlas.placements[i];
    const PageSize& page = atlas.pages[static_cast<std::size_t>(pl.page)];
    const float w = static_cast<float>(shapes[0][i].footprint.width);
    for (std::size_t k = 0; k < c.triangles.size(); ++k) {
      const std::uint32_t t = c.triangles[k];
      for (int j = 0; j < 3; ++j) {
        const glm::vec2 uv = c.uvs[3 * k + j];
        const glm::vec2 local = pl.rotated ? glm::vec2(uv.y, w - uv.x) : uv;
        // A corner can sit a hair (under the coverage tolerance) past the footprint's last
        // texel; at the page's side that would be just outside [0,1].
        const glm::vec2 size(page.width, page.height);
        const glm::vec2 texel = glm::clamp(glm::vec2(pl.offset) + local, glm::vec2(0.0f), size);
        atlas.uvs.cornerUVs[3 * t + j] = texel / size;
      }
      atlas.uvs.trianglePage[t] = pl.page;
      hasUV[t] = 1;
    }
  });
  // Degenerate triangles: each corner takes the UV its vertex has in a neighbouring chart, on
  // that chart's page, so export adds no vertex for them.
  std::vector<std::int64_t> cornerOfVertex(scene.positions.size(), -1);
  for (std::size_t t = 0; t < n; ++t)
    if (hasUV[t])
      for (int j = 0; j < 3; ++j)
        if (cornerOfVertex[scene.triangles[t][j]] < 0)
          cornerOfVertex[scene.triangles[t][j]] = static_cast<std::int64_t>(3 * t + j);
  for (std::size_t t = 0; t < n; ++t) {
    if (hasUV[t]) continue;
    std::int64_t anchor = -1;
    for (int j = 0; j < 3 && anchor < 0; ++j) anchor = cornerOfVertex[scene.triangles[t][j]];
    if (anchor < 0) {
      // No shared vertex: the nearest triangle of the same instance that has a chart.
      const PrimitiveInstance& inst = scene.instances[scene.triangleInstance[t]];
      for (std::uint32_t d = 1; d < inst.triangleCount && anchor < 0; ++d)
        for (std::int64_t s : {static_cast<std::int64_t>(t) - d, static_cast<std::int64_t>(t) + d})
          if (anchor < 0 && s >= inst.firstTriangle &&
              s < inst.firstTriangle + inst.triangleCount && hasUV[static_cast<std::size_t>(s)])
            anchor = 3 * s;
    }
    if (anchor < 0) continue;  // an instance with no chart at all keeps (0, 0) on page 0
    const int page = atlas.uvs.trianglePage[static_cast<std::size_t>(anchor / 3)];
    atlas.uvs.trianglePage[t] = page;
    for (int j = 0; j < 3; ++j) {
      const std::int64_t own = cornerOfVertex[scene.triangles[t][j]];
      const bool samePage =
          own >= 0 && atlas.uvs.trianglePage[static_cast<std::size_t>(own / 3)] == page;
      atlas.uvs.cornerUVs[3 * t + j] =
          atlas.uvs.cornerUVs[static_cast<std::size_t>(samePage ? own : anchor)];
    }
  }
  return atlas;
}

}  // namespace
}  // namespace lightbake

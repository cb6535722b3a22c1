// The placement search (placement_search.h). Placement follows the bottom-left rule of
// Baker, Coffman and Rivest ("Orthogonal Packings in Two Dimensions", SIAM J. Computing 9(4),
// 1980) and Chazelle ("The Bottom-Left Bin-Packing Heuristic: An Efficient Implementation",
// IEEE Trans. Computers 32(8), 1983), on bitmaps of arbitrary footprints rather than
// rectangles; the skip past a page row too short for the shape is the bad-character rule of
// Boyer and Moore ("A Fast String Searching Algorithm", CACM 20(10), 1977), turned on rows.
#include "pack/placement_search.h"

#include <algorithm>
#include <cstdlib>

namespace lightbake::packing {

namespace {

// How many rows from where a rectangle last fitted its search takes the shortcut through what it
// learnt there (see RectangleCache::Rectangle::lastBits).
constexpr int kNearRows = 4;

// Bit b says the test's run fits from mask bit i + b of `m`, a mask of its level.
inline std::uint64_t runsFrom(const std::uint64_t* m, const Shape::Test& test, int i) {
  const int step = 1 << test.level, tail = test.need - step;
  std::uint64_t bits = bitsAt(m, i + tail);
  for (int d = 0; d < tail; d += step) bits &= bitsAt(m, i + d);
  return bits;
}

// The x range of a shape `width` wide on `page`: the words of x in [0, page width - width], the
// last one cut to the x in range, and their groups.
struct XRange {
  int words;
  std::uint64_t lastWord, groups;
  XRange(const PageMasks& page, int width) {
    const int lastX = page.occupied.width - width;
    words = (lastX >> 6) + 1;
    lastWord = (lastX & 63) == 63 ? ~0ull : (std::uint64_t(2) << (lastX & 63)) - 1;
    const int lastGroup = (words - 1) >> page.groupShift;
    groups = lastGroup == 63 ? ~0ull : (std::uint64_t(2) << lastGroup) - 1;
  }
};

// The leftmost x in `groups` where `shape`'s grown footprint at row y meets nothing in `page`,
// or -1: 64 x at a time, in order, every row's run has to start a free run as long.
int firstFit(const PageMasks& page, const Shape& shape, int padding, int y, const XRange& range,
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
// no free run as long as the footprint's row there needs. `filters` are the shape's first tests
// as PlacementSearch::Filter.
int fitInRow(const PageMasks& page, const Shape& shape, int padding, int y, int& next,
             const PlacementSearch::Filter* filters, int filterCount) {
  const XRange range(page, shape.footprint.width);
  const int top = y - padding;  // the page row under grown row 0
  next = y + 1;
  // Per row, in test order: a page row whose longest free run is too short rules out this y
  // (below); else the groups where x may lie. A run of grown row r lies over mask bits from
  // x + start on, so x lies in the mask's groups shifted back by that many words' groups, or
  // one more when that is not a whole number of groups.
  std::uint64_t groups = range.groups;
  const int* longest = page.longestFreeRun.data() + y;
  const std::uint64_t* summary = page.summary.data() + y;
  for (int t = 0; t < filterCount && groups; ++t) {
    const PlacementSearch::Filter& f = filters[t];
    if (longest[f.longestAt] < f.need) {
      // That page row also rules out every higher y that puts a row needing as much over it:
      // skip to the first y that lands a row needing no more (or none) on it, as Boyer-Moore
      // skips on a mismatch. The highest short row skips furthest.
      int r = static_cast<int>(shape.requiredRun.size()) - 1;
      while (r > f.row && page.longestAt(top + r) >= shape.requiredRun[r]) --r;
      const int run = page.longestAt(top + r);
      int below = r - 1;
      while (below >= 0 && shape.requiredRun[below] > run) --below;
      next = y + r - below;
      return -1;
    }
    const std::uint64_t sum = summary[f.summaryAt];
    groups &= (sum >> f.q) | (f.straddles ? sum >> (f.q + 1) : 0);
  }
  return firstFit(page, shape, padding, y, range, groups);
}

// Whether the grown rectangle of `rect` (a rectangle's tested shape: every row the same run,
// from its start) fits somewhere at row c of `page`. When not, `next` is the first row where it
// may. Its rows are taken from the top down, for each x until one of them has no long enough
// free run starting there: that x is ruled out by a band of page rows from that row up, and so
// for every rectangle from row c to the one whose top row is the band's lowest. Groups of x
// whose rows have no such start at all, or page rows too short for any x, go first.
// Long: the scan and its shortcuts kept together.
bool rectangleFits(const PageMasks& page, RectangleCache::Rectangle& cached, int padding, int c,
                   int& next) {
  const Shape& rect = cached.shape;
  int& lastWord = cached.lastWord;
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
  // Where it fitted, for the next search near that row.
  auto fitted = [&](int j, std::uint64_t bits) {
    lastWord = j;
    cached.lastRow = c;
    cached.lastBits = bits;
    cached.lastVersion = page.version;
    return true;
  };
  if (lastWord >= 0 && cached.lastVersion == page.version) {
    // The x that fitted at lastRow, less those that the rows new to this row rule out: those of
    // grown rows from rows - d on (d > 0) or below -d (d < 0).
    const int d = c - cached.lastRow;
    if (d == 0) return true;
    if (std::abs(d) <= kNearRows && std::abs(d) < rows) {
      std::uint64_t fits = cached.lastBits;
      for (int r = d > 0 ? rows - d : 0, end = d > 0 ? rows : -d; r < end && fits; ++r)
        fits &= runsFrom(masks + page.rowIndex(top + r, test.level) * stride, test, 64 * lastWord);
      if (fits) return fitted(lastWord, fits);
    }
  }
  // Words found empty from an earlier row on (see Rectangle::deadFrom), passed over here.
  if (cached.deadFrom.empty()) {
    cached.deadFrom.assign(static_cast<std::size_t>(range.words), 1);
    cached.deadTo.assign(static_cast<std::size_t>(range.words), 0);
  }
  int* deadFrom = cached.deadFrom.data();
  int* deadTo = cached.deadTo.data();
  auto dead = [&](int j) { return deadFrom[j] <= c && c <= deadTo[j]; };
  // Word j found empty at row c, by the page rows of grown rows r on.
  auto died = [&](int j, int r) {
    deadFrom[j] = c;
    deadTo[j] = c + r;
  };
  int r;
  if (lastWord >= 0 && !dead(lastWord)) {
    const std::uint64_t fits = fitsIn(lastWord, r);
    if (fits) return fitted(lastWord, fits);
    died(lastWord, r);
  }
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
  // The words not known empty first; then those known empty from a band of rows lower than
  // the lowest found, scanned afresh (which finds a band at least as high): `next` is then what
  // a scan of every word gives.
  const std::uint64_t words = groups;
  int deadLowest = rows;
  for (; groups; groups &= groups - 1) {
    const int g = __builtin_ctzll(groups);
    for (int j = g << page.groupShift, end = std::min(range.words, (g + 1) << page.groupShift);
         j < end; ++j) {
      if (dead(j)) {
        deadLowest = std::min(deadLowest, deadTo[j] - c);
        continue;
      }
      const std::uint64_t fits = fitsIn(j, r);
      if (fits) return fitted(j, fits);
      died(j, r);
      lowest = std::min(lowest, r);
    }
  }
  for (groups = deadLowest < lowest ? words : 0; groups; groups &= groups - 1) {
    const int g = __builtin_ctzll(groups);
    for (int j = g << page.groupShift, end = std::min(range.words, (g + 1) << page.groupShift);
         j < end; ++j)
      if (dead(j) && deadTo[j] - c < lowest) {
        fitsIn(j, r);
        died(j, r);
        lowest = std::min(lowest, r);
      }
  }
  next = c + lowest + 1;
  return false;
}

}  // namespace

PlacementSearch::PlacementSearch(const PageMasks& page, const Shape& shape, int padding,
                                 const CandidateRows& candidates)
    : page_(page),
      shape_(shape),
      padding_(padding),
      candidates_(candidates),
      y_(std::max(0, candidates.from)) {
  // Only the first kFilterTests: the rest gain little on what they leave (firstFit tests them all
  // anyway), and a long thin chart with a hundred runs would pay for each at every row.
  filterCount_ = std::min(static_cast<int>(shape.tests.size()), kFilterTests);
  const int groupShift = page.groupShift;
  for (int t = 0; t < filterCount_; ++t) {
    const Shape::Test& test = shape.tests[static_cast<std::size_t>(t)];
    Filter& f = filters_[t];
    f.row = test.row;
    f.need = test.need;
    // Indices at row 0 of the search, linear in its row.
    f.longestAt = test.row - padding + page.margin;
    f.summaryAt = static_cast<int>(page.rowIndex(test.row - padding, test.level));
    f.q = (test.start >> 6) >> groupShift;
    f.straddles = (test.start & ((64 << groupShift) - 1)) != 0 && f.q < 63;
  }
  const Bitmap& occ = page.occupied;
  if (shape.footprint.width > occ.width || shape.footprint.height > occ.height ||
      shape.cells > page.freeCells)
    y_ = occ.height;
  seek();
}

bool PlacementSearch::test(glm::ivec2& at) {
  int next = y_ + 1;
  if (candidates_.core) {
    const int c = y_ + candidates_.coreRow;
    int after;
    if (!rectangleFits(page_, *candidates_.core, padding_, c, after)) {
      // No such rectangle fits at rows c to after - 1.
      std::uint64_t* rows = candidates_.core->rows.data();
      for (int k = c; k < std::min(after, page_.occupied.height); ++k)
        rows[k >> 6] &= ~(std::uint64_t(1) << (k & 63));
      y_ = next;
      seek();
      return false;
    }
  }
  const int x = fitInRow(page_, shape_, padding_, y_, next, filters_, filterCount_);
  if (x >= 0) {
    at = glm::ivec2(x, y_);
    return true;
  }
  y_ = next;
  seek();
  return false;
}

void PlacementSearch::seek() {
  if (!candidates_.core || exhausted()) return;
  const int words = (page_.occupied.height + 63) / 64;
  y_ = nextSetBit(candidates_.core->rows.data(), y_ + candidates_.coreRow, 64 * words) -
       candidates_.coreRow;
}

RectangleCache::Rectangle& RectangleCache::of(int w, int h, int padding, int pageHeight) {
  const std::uint64_t key = static_cast<std::uint64_t>(w) << 32 | static_cast<std::uint32_t>(h);
  auto [it, fresh] = rectangles_.try_emplace(key);
  Rectangle& rect = it->second;
  if (!fresh) return rect;
  rect.width = w;
  rect.height = h;
  rect.shape = rectangleShape(w, h, padding);
  const int words = (pageHeight + 63) / 64, last = pageHeight - h;
  // Rows 0 to height - h.
  std::vector<std::uint64_t>& rows = rect.rows;
  rows.resize(static_cast<std::size_t>(words));
  for (int k = 0; k < words; ++k)
    rows[static_cast<std::size_t>(k)] = 64 * k > last ? 0
                                        : last - 64 * k >= 63
                                            ? ~0ull
                                            : (std::uint64_t(2) << (last - 64 * k)) - 1;
  for (const Ref& other : list_)
    if (other.width <= w && other.height <= h)
      for (int k = 0; k < words; ++k)
        rows[static_cast<std::size_t>(k)] &= other.rect->rows[static_cast<std::size_t>(k)];
  list_.push_back(Ref{w, h, &rect});
  return rect;
}

}  // namespace lightbake::packing

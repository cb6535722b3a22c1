// Tested shapes (shape.h): a chart's footprint grown by the padding, its rows cut into runs
// ordered for the search, and the largest rectangle inside it, which the search uses to pass
// over rows where no such rectangle fits (see placement_search.h).
#include "pack/shape.h"

#include <algorithm>
#include <climits>
#include <utility>

#include "pack/page_masks.h"

namespace lightbake::packing {

namespace {

// The runs of the grown rows, in the order a search tests them: the middle row, the first and
// the last, then the midpoints between the rows tested, breadth first; a row's runs longest
// first. Rows next to each other lie over nearly the same free texels, so one that fails where
// its neighbour passed is rare; rows far apart rule out an x (or a row of the page) after fewer
// tests.
std::vector<Shape::Test> testsOf(const std::vector<glm::ivec2>& runs,
                                 const std::vector<int>& rowBegin) {
  // Scratch kept per thread: shapes are made by the thousand.
  thread_local std::vector<int> rows;
  thread_local std::vector<std::uint8_t> taken;
  thread_local std::vector<std::pair<int, int>> spans;
  rows.clear();
  std::vector<Shape::Test> order;
  const int h = static_cast<int>(rowBegin.size()) - 1;
  for (int r = 0; r < h; ++r)
    if (rowBegin[static_cast<std::size_t>(r) + 1] > rowBegin[static_cast<std::size_t>(r)])
      rows.push_back(r);
  const int n = static_cast<int>(rows.size());
  if (n == 0) return order;
  order.reserve(runs.size());
  taken.assign(rows.size(), 0);
  auto take = [&](int i) {
    if (taken[static_cast<std::size_t>(i)]) return;
    taken[static_cast<std::size_t>(i)] = 1;
    const int r = rows[static_cast<std::size_t>(i)];
    const std::size_t first = order.size();
    for (int k = rowBegin[static_cast<std::size_t>(r)];
         k < rowBegin[static_cast<std::size_t>(r) + 1]; ++k) {
      const glm::ivec2 run = runs[static_cast<std::size_t>(k)];
      order.push_back(Shape::Test{static_cast<std::int16_t>(r), static_cast<std::int16_t>(run.x),
                                  static_cast<std::int16_t>(run.y),
                                  static_cast<std::int16_t>(levelOf(run.y))});
    }
    // Longest first, ties in x order: an insertion sort, as a row has few runs.
    for (std::size_t k = first + 1; k < order.size(); ++k)
      for (std::size_t j = k; j > first && order[j - 1].need < order[j].need; --j)
        std::swap(order[j - 1], order[j]);
  };
  take(n / 2);
  take(0);
  take(n - 1);
  spans.assign({{0, n / 2}, {n / 2, n - 1}});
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

// Cells of the footprint grown by half the padding (rounded down): see Shape::halfGrownCells.
long long halfGrownCellsOf(const Bitmap& footprint, int padding) {
  const int k = padding / 2;
  const int words = (footprint.width + 2 * k + 63) / 64;
  // Scratch kept per thread: shapes are made by the thousand.
  thread_local std::vector<std::uint64_t> half, grown;
  half.assign(static_cast<std::size_t>(words) * (footprint.height + 2 * k), 0);
  grown.resize(static_cast<std::size_t>(words));
  for (int y = 0; y < footprint.height; ++y) {
    std::fill(grown.begin(), grown.end(), 0);
    std::copy(footprint.row(y), footprint.row(y) + footprint.words, grown.begin());
    growRight(grown.data(), words, 2 * k);
    for (int d = 0; d <= 2 * k; ++d) {
      std::uint64_t* dst = &half[static_cast<std::size_t>(y + d) * words];
      for (int j = 0; j < words; ++j) dst[j] |= grown[static_cast<std::size_t>(j)];
    }
  }
  long long cells = 0;
  for (std::uint64_t word : half) cells += __builtin_popcountll(word);
  return cells;
}

// The largest rectangle inside the tested shape (rows with their longest runs' starts
// `solidStart` and lengths s.requiredRun) into s.rectWidth, rectHeight and rectRow. Row spans [a,
// b] of the tested shape give rectangles as wide as their rows' common part.
void findLargestInnerRectangle(Shape& s, const std::vector<int>& solidStart, int padding) {
  const int h = static_cast<int>(s.requiredRun.size());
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
      if (static_cast<long long>(hi - lo - 2 * padding) * (h - a - 2 * padding) <= bestArea) break;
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

}  // namespace

Shape makeShape(Bitmap footprintIn, int padding, int fillGapsBelow, long long halfGrownCells) {
  Shape s;
  s.footprint = std::move(footprintIn);
  const Bitmap& footprint = s.footprint;
  const int fh = footprint.height, h = footprint.height + 2 * padding;
  for (std::uint64_t word : footprint.bits) s.cells += __builtin_popcountll(word);
  s.halfGrownCells = halfGrownCells >= 0 ? halfGrownCells : halfGrownCellsOf(footprint, padding);
  // Row y of the footprint grown by the padding holds footprint rows y - 2 padding to y, each
  // grown 2 padding to the right. Its gaps narrower than fillGapsBelow are filled: a placement
  // then never threads a chart through such a gap (a small loss), and rows of fewer, longer
  // runs let the search jump past whole occupied runs. Occupancy stays the exact footprint.
  // Scratch kept per thread: shapes are made by the thousand.
  thread_local Bitmap grown;
  grown.width = footprint.width + 2 * padding;
  grown.height = 1;
  grown.words = (grown.width + 63) / 64;
  grown.bits.resize(static_cast<std::size_t>(grown.words));
  thread_local std::vector<glm::ivec2> runs;  // (start, length), row after row
  thread_local std::vector<int> rowBegin, longestStart;
  runs.clear();
  rowBegin.assign(static_cast<std::size_t>(h) + 1, 0);
  longestStart.assign(static_cast<std::size_t>(h), -1);
  s.requiredRun.assign(h, 0);
  for (int y = 0; y < h; ++y) {
    std::fill(grown.bits.begin(), grown.bits.end(), 0);
    for (int src = std::max(0, y - 2 * padding); src <= std::min(fh - 1, y); ++src)
      for (int k = 0; k < footprint.words; ++k) grown.bits[k] |= footprint.row(src)[k];
    growRight(grown.bits.data(), grown.words, 2 * padding);
    const std::size_t begin = runs.size();
    for (int x = nextBit(grown, 0, 0, true); x < grown.width;) {
      const int end = nextBit(grown, 0, x, false);
      if (runs.size() > begin && x - (runs.back().x + runs.back().y) < fillGapsBelow)
        runs.back().y = end - runs.back().x;
      else
        runs.emplace_back(x, end - x);
      x = end < grown.width ? nextBit(grown, 0, end, true) : grown.width;
    }
    rowBegin[static_cast<std::size_t>(y) + 1] = static_cast<int>(runs.size());
    for (std::size_t k = begin; k < runs.size(); ++k)
      if (runs[k].y > s.requiredRun[y]) {
        s.requiredRun[y] = runs[k].y;
        longestStart[static_cast<std::size_t>(y)] = runs[k].x;
      }
  }
  findLargestInnerRectangle(s, longestStart, padding);
  s.tests = testsOf(runs, rowBegin);
  return s;
}

// A solid w x h rectangle's tested shape, for searches only (its footprint holds no bits, as it
// is never placed).
Shape rectangleShape(int w, int h, int padding) {
  Shape s;
  s.footprint.width = w;
  s.footprint.height = h;
  s.cells = w * h;
  s.requiredRun.assign(static_cast<std::size_t>(h + 2 * padding), w + 2 * padding);
  std::vector<int> rowBegin(s.requiredRun.size() + 1);
  for (std::size_t r = 0; r < rowBegin.size(); ++r) rowBegin[r] = static_cast<int>(r);
  s.tests = testsOf(std::vector<glm::ivec2>(s.requiredRun.size(), glm::ivec2(0, w + 2 * padding)),
                    rowBegin);
  return s;
}

}  // namespace lightbake::packing

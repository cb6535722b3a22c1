// Tested shapes (shape.h): a chart's footprint grown by the padding, its rows made solid and
// ordered for the search, and the largest rectangle inside it, which the search uses to pass
// over rows where no such rectangle fits (see placement_search.h).
#include "pack/shape.h"

#include <algorithm>
#include <climits>
#include <utility>

#include "pack/page_masks.h"

namespace lightbake::packing {

namespace {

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

// Cells of the footprint grown by half the padding (rounded down): see Shape::halfGrownCells.
long long halfGrownCellsOf(const Bitmap& footprint, int padding) {
  const int k = padding / 2;
  Bitmap half(footprint.width + 2 * k, footprint.height + 2 * k);
  std::vector<std::uint64_t> grown(static_cast<std::size_t>(half.words));
  for (int y = 0; y < footprint.height; ++y) {
    std::fill(grown.begin(), grown.end(), 0);
    std::copy(footprint.row(y), footprint.row(y) + footprint.words, grown.begin());
    growRight(grown.data(), half.words, 2 * k);
    for (int d = 0; d <= 2 * k; ++d) {
      std::uint64_t* dst = half.row(y + d);
      for (int j = 0; j < half.words; ++j) dst[j] |= grown[static_cast<std::size_t>(j)];
    }
  }
  long long cells = 0;
  for (std::uint64_t word : half.bits) cells += __builtin_popcountll(word);
  return cells;
}

// The largest rectangle inside the tested shape (rows with their runs' starts `solidStart` and
// lengths s.requiredRun) into s.rectWidth, rectHeight and rectRow. Row spans [a, b] of the tested
// shape give rectangles as wide as their rows' common part.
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

Shape makeShape(Bitmap footprintIn, int padding) {
  Shape s;
  s.footprint = std::move(footprintIn);
  const Bitmap& footprint = s.footprint;
  const int fh = footprint.height, h = footprint.height + 2 * padding;
  for (std::uint64_t word : footprint.bits) s.cells += __builtin_popcountll(word);
  s.halfGrownCells = halfGrownCellsOf(footprint, padding);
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
  findLargestInnerRectangle(s, solidStart, padding);
  s.tests = testsOf(solidStart, s.requiredRun);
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
  s.tests = testsOf(std::vector<int>(s.requiredRun.size(), 0), s.requiredRun);
  return s;
}

}  // namespace lightbake::packing

// The page masks (page_masks.h): built once per page, then kept current row by row as charts
// land, touching only the bits whose runs reach into the texels taken.
#include "pack/page_masks.h"

namespace lightbake::packing {

namespace {

// Word j of row y's free texels, bit i for column 64 j + i - padding: columns past the sides
// by up to the padding count as free, those past the span do not.
std::uint64_t freeWord(const PageMasks& page, int y, int j) {
  std::uint64_t word = ~bitmapBits(page.occupied, y, 64 * j - page.margin);
  const int left = page.span - 64 * j;
  return left >= 64 ? word : left > 0 ? word & ((std::uint64_t(1) << left) - 1) : 0;
}

// The longest run of free texels of row y.
int longestRun(const PageMasks& page, int y) {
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
void updateMasks(PageMasks& page, int y, int first, int last, int padding) {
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

}  // namespace

PageMasks emptyPage(int w, int h, int padding) {
  PageMasks page;
  page.occupied = Bitmap(w, h);
  page.freeCells = static_cast<long long>(w) * h;
  page.margin = padding;
  page.span = w + 2 * padding;
  page.rows = h + 2 * padding;
  page.longestFreeRun.assign(static_cast<std::size_t>(page.rows), page.span);
  page.levels = levelOf(page.span) + 1;
  page.minLevel = std::min({kLowestKeptLevelCap, levelOf(2 * padding + 1), page.levels - 1});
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
  // Each level's first row written, then copied over the rows after it in doubling blocks:
  // megabytes at memory speed, not a row at a time.
  const std::size_t stride = static_cast<std::size_t>(page.stride);
  const std::size_t rows = static_cast<std::size_t>(page.rows);
  page.runMasks.resize(kept * rows * stride);
  page.summary.resize(kept * rows);
  for (std::size_t k = 0; k < kept; ++k) {
    std::uint64_t* level = &page.runMasks[k * rows * stride];
    std::copy(masks.begin() + k * stride, masks.begin() + (k + 1) * stride, level);
    for (std::size_t done = 1; done < rows;) {
      const std::size_t n = std::min(done, rows - done);
      std::copy(level, level + n * stride, level + done * stride);
      done += n;
    }
    std::fill(page.summary.begin() + k * rows, page.summary.begin() + (k + 1) * rows, sums[k]);
  }
  return page;
}

// Marks the footprint occupied and updates its rows' masks and longest runs. A placement's
// grown footprint met nothing, so each of its rows lay inside one free run: a row's longest run
// changes only when that one was it.
void occupy(PageMasks& page, const Bitmap& footprint, glm::ivec2 at, int padding) {
  ++page.version;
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

}  // namespace lightbake::packing

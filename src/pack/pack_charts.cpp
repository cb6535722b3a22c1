// The packing driver: charts prepared (prepare_charts.h), ordered largest first, then placed
// one after another, each on the first page with room, where the placement search
// (placement_search.h) finds the lowest, then leftmost, position for its footprint in either
// orientation, so that small charts fill the gaps that large ones leave. With power-of-two pages
// the last page is then packed again into the smallest power-of-two page that holds its charts.
#include <algorithm>
#include <atomic>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <numeric>
#include <thread>
#include <tuple>

#include <fmt/format.h>

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include "geometry/coverage.h"
#include "pack/extent_packing.h"
#include "pack/pack_internal.h"
#include "pack/placement_search.h"
#include "pack/prepare_charts.h"
#include "pack/shape.h"

namespace lightbake::packing {

namespace {

// FNV-1a (64-bit), the key of a footprint: charts with equal keys resume each other's search.
constexpr std::uint64_t kFnvOffsetBasis = 1469598103934665603ull;
constexpr std::uint64_t kFnvPrime = 1099511628211ull;
// Tested shapes keep every gap of their grown rows (see makeShape): charts then interlock where
// their outlines allow, which on curved charts saves far more than it costs the search.
constexpr int kFillGapsBelow = 1;
// The smallest page side a shrunk last page is tried at, in texels.
constexpr int kSmallestPageSide = 8;

// The charts as packed, each small enough for a page and oriented, in atlas.charts, with the
// warnings of those that had to be scaled.
void prepareCharts(const Scene& scene, Charts& charts, int pageSize, double eps, Atlas& atlas) {
  atlas.charts.mode = charts.mode;
  atlas.charts.texelsPerUnit = charts.texelsPerUnit;
  // Each chart on its own, in parallel; the pieces keep the charts' order.
  std::vector<std::vector<Chart>> pieces(charts.charts.size());
  std::vector<std::vector<std::string>> warnings(charts.charts.size());
  tbb::parallel_for(std::size_t(0), charts.charts.size(), [&](std::size_t i) {
    splitToFit(std::move(charts.charts[i]), pageSize, eps, pieces[i], warnings[i]);
  });
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    for (Chart& c : pieces[i]) atlas.charts.charts.push_back(std::move(c));
    for (std::string& w : warnings[i]) atlas.warnings.push_back(std::move(w));
  }
  const std::vector<Chart>& all = atlas.charts.charts;
  atlas.charts.chartOfTriangle.assign(scene.triangles.size(), -1);
  for (std::size_t i = 0; i < all.size(); ++i)
    for (std::uint32_t t : all[i].triangles)
      atlas.charts.chartOfTriangle[t] = static_cast<std::int32_t>(i);
}

// Longest side first, then area: long charts go down while the page is open, and equal sizes
// follow each other (they resume one another's search).
std::vector<std::uint32_t> packingOrder(const std::vector<Chart>& all, double eps) {
  std::vector<glm::ivec2> extents(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) extents[i] = extentOf(all[i], eps);
  std::vector<std::uint32_t> order(all.size());
  std::iota(order.begin(), order.end(), 0u);
  auto sizeKey = [&](std::uint32_t i) {
    const glm::ivec2 e = extents[i];
    return std::make_tuple(std::max(e.x, e.y), static_cast<long long>(e.x) * e.y);
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return sizeKey(a) > sizeKey(b); });
  return order;
}

// The charts' shapes in both orientations, and a key of each footprint: charts with the same
// footprint resume where the previous one was placed. They are made in packing order, on another
// thread while the packing runs, when there is one: made_[k] says chart order[k]'s are, by
// whichever thread took it first.
class ChartShapes {
 public:
  ChartShapes(const std::vector<Chart>& charts, const std::vector<std::uint32_t>& order, double eps,
              const PackOptions& options)
      : charts_(charts),
        order_(order),
        eps_(eps),
        options_(options),
        symmetric_(charts.size(), 0),
        key_(charts.size()),
        made_(new std::atomic<bool>[charts.size()]) {
    for (int r = 0; r < (options.rotate ? 2 : 1); ++r) shapes_[r].resize(charts.size());
    for (std::size_t k = 0; k < charts.size(); ++k)
      made_[k].store(false, std::memory_order_relaxed);
  }

  // Makes the shapes of the next chart in order nobody took yet; false when none is left.
  bool makeNext() {
    const std::size_t k = taken_.fetch_add(1);
    if (k >= charts_.size()) return false;
    const std::uint32_t i = order_[k];
    shapes_[0][i] = makeShape(footprintOf(charts_[i], eps_), options_.padding, kFillGapsBelow);
    const Bitmap& f = shapes_[0][i].footprint;
    if (options_.rotate) {
      Bitmap turned = rotated(f);
      // A footprint that a quarter turn leaves unchanged has nothing to gain from it.
      if (turned.width == f.width && turned.bits == f.bits) symmetric_[i] = 1;
      shapes_[1][i] = makeShape(std::move(turned), options_.padding, kFillGapsBelow,
                                shapes_[0][i].halfGrownCells);
    }
    std::uint64_t h = kFnvOffsetBasis ^ (static_cast<std::uint64_t>(f.width) << 32) ^
                      static_cast<std::uint64_t>(f.height);
    for (std::uint64_t word : f.bits) h = (h ^ word) * kFnvPrime;
    key_[i] = h;
    made_[k].store(true, std::memory_order_release);
    return true;
  }
  // Returns once chart order[k]'s shapes are made, making others' meanwhile.
  void waitFor(std::size_t k) {
    while (!made_[k].load(std::memory_order_acquire))
      if (!makeNext()) std::this_thread::yield();
  }

  // Chart i's shape, unturned (0) or turned by a quarter (1).
  const Shape& shape(int rotation, std::uint32_t i) const { return shapes_[rotation][i]; }
  // 2 when chart i is worth trying turned, else 1.
  int orientations(std::uint32_t i) const { return options_.rotate && !symmetric_[i] ? 2 : 1; }
  std::uint64_t key(std::uint32_t i) const { return key_[i]; }

 private:
  const std::vector<Chart>& charts_;
  const std::vector<std::uint32_t>& order_;
  double eps_;
  const PackOptions& options_;
  std::vector<Shape> shapes_[2];
  std::vector<std::uint8_t> symmetric_;
  std::vector<std::uint64_t> key_;
  std::unique_ptr<std::atomic<bool>[]> made_;
  std::atomic<std::size_t> taken_{0};
};

// Where a search put a chart on a page.
struct FitOnPage {
  bool found = false;
  glm::ivec2 at{0};
  int rotation = 0;
};

// Places charts onto pages. Holds no state of its own, so that trials of different page sizes
// may run at once.
class Packer {
 public:
  // `turns` false: charts are placed as prepared only, never turned (a second orientation
  // policy that the fitting of a last page of few charts also tries).
  Packer(ChartShapes& shapes, const PackOptions& options, bool turns = true)
      : shapes_(shapes), options_(options), turns_(turns) {}

  // Charts go in order, each to the first page (from its resume hint on) that has room, where
  // the search of that page puts it; when `waiting`, `which` is the packing order, and chart
  // which[k] waits for its shapes. `held`, when given, is the first trial (in order) known to
  // hold everything: trial `self` gives up once an earlier one does, as it could only lose.
  // False when some chart fits no page that may be had (growPages: up to maxPages of w x h;
  // else only those already in `pages`, or one new page when there is none).
  bool packInto(std::vector<Page>& pages, const std::vector<std::uint32_t>& which, int w, int h,
                bool growPages, bool waiting, std::vector<ChartPlacement>& placed,
                const std::atomic<std::size_t>* held = nullptr, std::size_t self = 0) const {
    std::map<std::uint64_t, std::pair<int, int>> resume;  // shape -> (page, row)
    auto hintOf = [&](std::uint32_t i) {
      auto hint = resume.find(shapes_.key(i));
      return hint != resume.end() ? hint->second : std::pair<int, int>(0, 0);
    };
    auto commit = [&](std::uint32_t i, std::size_t p, const FitOnPage& fit) {
      occupy(pages[p].masks, shapes_.shape(fit.rotation, i).footprint, fit.at, options_.padding);
      placed[i] = ChartPlacement{static_cast<int>(p), fit.at, fit.rotation == 1};
      // Both orientations were searched below `at.y` on this page and found nothing.
      resume[shapes_.key(i)] = {static_cast<int>(p), fit.at.y};
    };
    // Places chart i on page startPage or a later one (from row startRow on the first): false
    // when it fits none that may be had.
    auto placeFrom = [&](std::uint32_t i, std::size_t startPage, int startRow) {
      for (std::size_t p = startPage;; ++p) {
        if (p == pages.size()) {
          if (!growPages && !pages.empty()) return false;
          if (static_cast<int>(pages.size()) >= options_.maxPages) return false;
          pages.push_back(Page{emptyPage(w, h, options_.padding), RectangleCache{}});
        }
        CandidateRows candidates[2];
        candidatesOn(pages[p], i, p == startPage ? startRow : 0, candidates);
        const FitOnPage fit = searchPage(pages[p].masks, i, candidates);
        if (fit.found) {
          commit(i, p, fit);
          return true;
        }
        if (p + 1 == pages.size() && pages[p].masks.freeCells == static_cast<long long>(w) * h)
          return false;  // does not fit an empty page
      }
    };
    for (std::size_t k = 0; k < which.size(); ++k) {
      if (held && held->load(std::memory_order_relaxed) < self) return false;
      if (waiting) shapes_.waitFor(k);
      const std::pair<int, int> hint = hintOf(which[k]);
      if (!placeFrom(which[k], static_cast<std::size_t>(hint.first), hint.second)) return false;
    }
    return true;
  }

 private:
  // The rows chart i may go to on `page`, per orientation, from `startRow` on: where the largest
  // rectangle inside its shape may fit. Makes the rectangles it needs, so not while searches of
  // this page run.
  void candidatesOn(Page& page, std::uint32_t i, int startRow, CandidateRows candidates[2]) const {
    const int orientations = orientationsOf(i);
    for (int r = 0; r < 2; ++r) {
      candidates[r] = CandidateRows{startRow, nullptr, 0};
      if (r >= orientations) continue;
      const Shape& shape = shapes_.shape(r, i);
      if (shape.rectWidth > 0)
        candidates[r] =
            CandidateRows{startRow,
                          &page.rectangles.of(shape.rectWidth, shape.rectHeight, options_.padding,
                                              page.masks.occupied.height),
                          shape.rectRow};
    }
  }

  // The lowest, then leftmost, place for chart i on `page`, in either orientation (ties:
  // unturned). The two searches take turns a row at a time, the one further behind first (ties:
  // unturned), each up to the row where the other found a place: past it, it could only lose.
  FitOnPage searchPage(const PageMasks& page, std::uint32_t i,
                       const CandidateRows candidates[2]) const {
    const int orientations = orientationsOf(i);
    PlacementSearch searches[2] = {
        PlacementSearch(page, shapes_.shape(0, i), options_.padding, candidates[0]),
        PlacementSearch(page, shapes_.shape(orientations - 1, i), options_.padding,
                        candidates[orientations - 1])};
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
    FitOnPage best;
    for (int r = 0; r < orientations; ++r)
      if (found[r] &&
          (!best.found || at[r].y < best.at.y || (at[r].y == best.at.y && at[r].x < best.at.x)))
        best = FitOnPage{true, at[r], r};
    return best;
  }

  int orientationsOf(std::uint32_t i) const { return turns_ ? shapes_.orientations(i) : 1; }

  ChartShapes& shapes_;
  const PackOptions& options_;
  bool turns_;
};

// The power-of-two page sizes, smaller than `crop`, worth a trial for charts that need `cells`
// (grown by half the padding), smallest first (ties: the squarer). Pages are no more elongated
// than PackOptions::maxAspect (2:1 by default): longer strips pack badly (and cost a trial each).
std::vector<glm::ivec2> smallerPageSizes(glm::ivec2 crop, long long cells, int pageSize,
                                         int halfPadding, float maxAspect) {
  std::vector<glm::ivec2> sizes;
  for (int w = kSmallestPageSide; w <= pageSize; w *= 2)
    for (int h = kSmallestPageSide; h <= pageSize; h *= 2)
      if (static_cast<long long>(w + 2 * halfPadding) * (h + 2 * halfPadding) >= cells &&
          static_cast<long long>(w) * h < static_cast<long long>(crop.x) * crop.y &&
          std::max(w, h) <= static_cast<double>(maxAspect) * std::min(w, h))
        sizes.emplace_back(w, h);
  std::stable_sort(sizes.begin(), sizes.end(), [](const glm::ivec2& a, const glm::ivec2& b) {
    const long long aa = static_cast<long long>(a.x) * a.y, bb = static_cast<long long>(b.x) * b.y;
    return aa < bb || (aa == bb && std::abs(a.x - a.y) < std::abs(b.x - b.y));
  });
  return sizes;
}

// The first of `sizes` (in order) whose page holds the charts `mine`, packed into it alone, and
// their placements there (in `placed`, from `placements` for the other charts); sizes.size()
// when none does. Sizes are tried as many at once as there are threads: each thread takes the
// next size, unless one before it already held everything; a trial gives up once one before it
// holds everything, so the same one wins whatever the thread count.
std::size_t firstThatHolds(const Packer& packer, const std::vector<std::uint32_t>& mine,
                           const std::vector<glm::ivec2>& sizes,
                           const std::vector<ChartPlacement>& placements,
                           std::vector<ChartPlacement>& placed) {
  std::vector<std::vector<ChartPlacement>> trial(sizes.size());
  std::atomic<std::size_t> next{0}, held{sizes.size()};
  auto trials = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < sizes.size() && k < held.load();) {
      trial[k] = placements;
      std::vector<Page> pages;
      if (!packer.packInto(pages, mine, sizes[k].x, sizes[k].y, false, false, trial[k], &held, k))
        continue;
      for (std::size_t b = held.load(); k < b && !held.compare_exchange_weak(b, k);) {
      }
    }
  };
  const int threads = std::min(tbb::this_task_arena::max_concurrency(),
                               static_cast<int>(std::max<std::size_t>(1, sizes.size())));
  tbb::parallel_for(0, threads, [&](int) { trials(); });
  const std::size_t k = held.load();
  if (k < sizes.size()) placed = std::move(trial[k]);
  return k;
}

// With power-of-two pages, the last page shrinks to the smallest size that holds what it got:
// cropped to the power-of-two size that covers its charts, or packed again into a smaller
// power-of-two page when one holds them.
void shrinkLastPage(const Packer& packer, const ChartShapes& shapes,
                    const std::vector<std::uint32_t>& order, int pageSize, int padding,
                    float maxAspect, Atlas& atlas) {
  const int last = static_cast<int>(atlas.pages.size()) - 1;
  std::vector<std::uint32_t> mine;
  long long cells = 0;
  for (std::uint32_t i : order)
    if (atlas.placements[i].page == last) {
      mine.push_back(i);
      cells += shapes.shape(0, i).halfGrownCells;
    }
  // Pages no more elongated than maxAspect, as in smallerPageSizes.
  glm::ivec2 used(1), crop(1);
  for (std::uint32_t i : mine) {
    const ChartPlacement& pl = atlas.placements[i];
    const Bitmap& f = shapes.shape(pl.rotated ? 1 : 0, i).footprint;
    used = glm::max(used, pl.offset + glm::ivec2(f.width, f.height));
  }
  while (crop.x < used.x) crop.x *= 2;
  while (crop.y < used.y) crop.y *= 2;
  while (crop.x > static_cast<double>(maxAspect) * crop.y) crop.y *= 2;
  while (crop.y > static_cast<double>(maxAspect) * crop.x) crop.x *= 2;
  atlas.pages[static_cast<std::size_t>(last)] = PageSize{crop.x, crop.y};
  // Only smaller sizes need a trial; not those without room for the charts grown by half the
  // padding either, as they would only fail.
  const std::vector<glm::ivec2> sizes =
      smallerPageSizes(crop, cells, pageSize, padding / 2, maxAspect);
  std::vector<ChartPlacement> placed;
  const std::size_t k = firstThatHolds(packer, mine, sizes, atlas.placements, placed);
  if (k < sizes.size()) {
    for (std::uint32_t i : mine) {
      atlas.placements[i] = placed[i];
      atlas.placements[i].page = last;
    }
    atlas.pages[static_cast<std::size_t>(last)] = PageSize{sizes[k].x, sizes[k].y};
  }
}

// Without power-of-two pages, every page is cropped to what it holds.
void cropPages(const ChartShapes& shapes, Atlas& atlas) {
  for (PageSize& page : atlas.pages) page = PageSize{1, 1};
  for (std::size_t i = 0; i < atlas.placements.size(); ++i) {
    const ChartPlacement& pl = atlas.placements[i];
    const Bitmap& f = shapes.shape(pl.rotated ? 1 : 0, static_cast<std::uint32_t>(i)).footprint;
    PageSize& page = atlas.pages[static_cast<std::size_t>(pl.page)];
    page.width = std::max(page.width, pl.offset.x + f.width);
    page.height = std::max(page.height, pl.offset.y + f.height);
  }
}

// How far charts placed by `placed` reach on `page` (at least 1 x 1).
glm::ivec2 extentOnPage(const ChartShapes& shapes, const std::vector<std::uint32_t>& which,
                        const std::vector<ChartPlacement>& placed) {
  glm::ivec2 used(1);
  for (std::uint32_t i : which) {
    const ChartPlacement& pl = placed[i];
    const Bitmap& f = shapes.shape(pl.rotated ? 1 : 0, i).footprint;
    used = glm::max(used, pl.offset + glm::ivec2(f.width, f.height));
  }
  return used;
}

// `size` with its shorter side grown until it is no more elongated than maxAspect (the charts
// stay where they are; the page only gets room).
glm::ivec2 withAspect(glm::ivec2 size, float maxAspect, int pageSize) {
  const double a = maxAspect;
  if (size.x > a * size.y) size.y = std::min(pageSize, static_cast<int>(std::ceil(size.x / a)));
  if (size.y > a * size.x) size.x = std::min(pageSize, static_cast<int>(std::ceil(size.y / a)));
  return size;
}

// The aspects (long side : short side) a last page is tried at, up to maxAspect, squarest first;
// each but the square both ways (negative: taller than wide).
// Pages of few charts (kFewCharts or fewer, cheap to pack) are tried at more aspects.
std::vector<double> trialAspects(float maxAspect, bool few) {
  std::vector<double> aspects{1.0};
  const std::vector<double> some{1.25, 1.5, 1.75, 2.0, 3.0, 4.0};
  const std::vector<double> more{1.125, 1.25, 1.375, 1.5, 1.625, 1.75, 1.875, 2.0, 2.5, 3.0, 4.0};
  for (double a : few ? more : some)
    if (a <= maxAspect) {
      aspects.push_back(a);
      aspects.push_back(-a);
    }
  if (maxAspect > 4.0f) {
    aspects.push_back(maxAspect);
    aspects.push_back(-maxAspect);
  }
  return aspects;
}

// A last page of more charts than this is tried at a few sizes only, and only when its crop is
// more elongated than maxAspect: each trial packs them all, and with that many charts the crop
// of the lowest-then-leftmost packing leaves little to gain.
constexpr std::size_t kChartsForFullSearch = 2000;
// A last page of at most this many charts is searched finer: more aspects, sides to 1/128.
constexpr std::size_t kFewCharts = 500;
// Many charts fill about this much of a page with their cells grown by half the padding (the
// dutch ship 0.93, zdm2 0.97): a page that they should fill is a little wider than that
// suggests, so that it comes out square or taller, never too wide.
constexpr double kExpectedFill = 0.97;
// Charts whose square page would take less than this share of a full page go to that square
// page first: packing them would rarely fail there.
constexpr double kOnePageShare = 0.6;

// A last page of at most this many charts is also tried in a second order (see trialOrders).
constexpr std::size_t kChartsForTwoOrders = 64;
// A last page of at most this many charts is also packed into strips of many widths, in more
// orders and with charts never turned (see trialOrders and stripSearch), the packings placing
// at most about kSearchBudget charts in all: about 0.1 s on the bench's small scenes. Not for more
// charts: spot's 66 gained nothing from it, and its pack time went from 0.07 to 0.2 s.
constexpr std::size_t kChartsForManyOrders = 48;
constexpr long long kSearchBudget = 8000;
// A last page of at most this many charts is also packed by the extent rule (extent_packing.h),
// in orders and towards aspects in turn while the packings so far have tested fewer rows than a
// budget: the smaller one where stripSearch ran too, so that the pack time of a small scene stays
// near where that left it (a row test costs 0.3 to 1 microseconds on the bench's small scenes).
// The packings that gained on the Cornell box OBJ, spot and the sphere lie within these.
constexpr std::size_t kChartsForExtentSearch = 128;
constexpr long long kExtentSearchBudget = 100000, kExtentSearchBudgetAfterStrips = 50000;

// One way to pack a last page's charts: their order, and whether they may be turned.
struct Trial {
  std::vector<std::uint32_t> order;
  bool turns = true;
};

// The trials of a last page's charts: the packing order and, for very few charts, largest
// bounding rectangle first too: which packs tighter depends on their shapes (a sphere's 11
// charts: 0.547 then 0.572 of the page; the Cornell box OBJ's 20: 0.887 then 0.891). For few
// charts then, as xatlas's bruteForce searches more, more orders (by cells, height, width,
// perimeter, each descending, ties in packing order), each with and without turns, and the
// first two without turns; orders equal to an earlier one are left out.
std::vector<Trial> trialOrders(const ChartShapes& shapes, const std::vector<std::uint32_t>& mine) {
  std::vector<Trial> trials{Trial{mine, true}};
  if (mine.size() > kChartsForTwoOrders) return trials;
  auto sortedBy = [&](auto key) {
    std::vector<std::uint32_t> sorted = mine;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return key(a) > key(b); });
    return sorted;
  };
  auto foot = [&](std::uint32_t i) -> const Bitmap& { return shapes.shape(0, i).footprint; };
  std::vector<std::vector<std::uint32_t>> orders{mine};
  orders.push_back(sortedBy(
      [&](std::uint32_t i) { return static_cast<long long>(foot(i).width) * foot(i).height; }));
  const std::size_t first = orders.size();
  if (mine.size() > kChartsForManyOrders) {
    for (std::size_t k = 1; k < first; ++k) trials.push_back(Trial{orders[k], true});
    return trials;
  }
  orders.push_back(sortedBy([&](std::uint32_t i) { return shapes.shape(0, i).halfGrownCells; }));
  orders.push_back(sortedBy([&](std::uint32_t i) { return foot(i).height; }));
  orders.push_back(sortedBy([&](std::uint32_t i) { return foot(i).width; }));
  orders.push_back(sortedBy([&](std::uint32_t i) { return foot(i).width + foot(i).height; }));
  auto seen = [&](std::size_t k) {
    return std::find(orders.begin(), orders.begin() + static_cast<std::ptrdiff_t>(k), orders[k]) !=
           orders.begin() + static_cast<std::ptrdiff_t>(k);
  };
  for (std::size_t k = 1; k < first; ++k) trials.push_back(Trial{orders[k], true});
  for (std::size_t k = 0; k < first; ++k) trials.push_back(Trial{orders[k], false});
  for (std::size_t k = first; k < orders.size(); ++k)
    if (!seen(k)) {
      trials.push_back(Trial{orders[k], true});
      trials.push_back(Trial{orders[k], false});
    }
  return trials;
}

// A last page of few charts, as xatlas's bruteForce searches: in each trial, the charts are
// packed into strips of many widths (lowest then leftmost, as tall as a page smaller than the best
// so far may be), from the width of a page of maxAspect that they would fill (grown by half the
// padding) to that of one as wide the other way, evenly spaced, as many as kSearchBudget affords,
// each cropped to what they reach. True when one is smaller than `bestArea`: the smallest (ties:
// the first trial, then the narrowest) then is in `best`, its page in `size`. One after another.
bool stripSearch(const Packer& packer, const Packer& unturned, const ChartShapes& shapes,
                 const std::vector<Trial>& trials, long long cells, const PackOptions& options,
                 const std::vector<ChartPlacement>& placements, long long& bestArea,
                 std::vector<ChartPlacement>& best, glm::ivec2& size) {
  const int pageSize = pageSide(options);
  const double a = options.maxAspect;
  const int half = options.padding / 2;
  const std::vector<std::uint32_t>& mine = trials[0].order;
  const int lo = std::max(1, static_cast<int>(std::sqrt(cells / a)) - 2 * half);
  const int hi = std::min(pageSize, static_cast<int>(std::ceil(std::sqrt(cells * a))));
  if (hi < lo) return false;
  const long long perTrial =
      kSearchBudget / static_cast<long long>(std::max<std::size_t>(1, mine.size() * trials.size()));
  const int count = static_cast<int>(std::min<long long>(hi - lo + 1, std::max(2ll, perTrial)));
  bool improved = false;
  std::vector<ChartPlacement> placed;
  for (const Trial& trial : trials)
    for (int k = 0; k < count; ++k) {
      const int w =
          count == 1 ? lo
                     : lo + static_cast<int>((static_cast<long long>(k) * (hi - lo)) / (count - 1));
      // Skipped when a page this wide, within maxAspect and with room for the cells, is no
      // smaller than the best so far (a heuristic: the crop may come out narrower).
      const long long least =
          std::max<long long>(static_cast<long long>(std::ceil(w / a)),
                              std::max<long long>(1, cells / (w + 2 * half) - 2 * half));
      if (static_cast<long long>(w) * least >= bestArea) continue;
      // Only as tall as a page smaller than the best so far may be (the packing of a page with
      // much room to spare costs far more, and cannot win).
      const int h = static_cast<int>(std::min<long long>(pageSize, (bestArea - 1) / w));
      if (h < 1) continue;
      placed = placements;
      std::vector<Page> pages;
      if (!(trial.turns ? packer : unturned)
               .packInto(pages, trial.order, w, h, false, false, placed))
        continue;
      const glm::ivec2 d =
          withAspect(extentOnPage(shapes, mine, placed), options.maxAspect, pageSize);
      if (static_cast<long long>(d.x) * d.y < bestArea && d.x <= pageSize && d.y <= pageSize) {
        bestArea = static_cast<long long>(d.x) * d.y;
        best = placed;
        size = d;
        improved = true;
      }
    }
  return improved;
}

// Without power-of-two pages, every page is cropped to what it holds, and the last one becomes
// the smallest rectangle, no more elongated than maxAspect, that its charts pack into: in each
// of its trial orders and at each of a few aspects in turn, the least short side at which they
// pack is bisected (every step a packing of the page's charts, from the side at which they
// would fill the page to the side at which it would be as large as the best so far), then
// cropped to what they cover; then, for few charts, stripSearch. The smallest wins (ties: the
// first order, then the first aspect, then the bisection over the strips). One after another,
// so the result is the same at any thread count.
// Long: one search, its bounds and bisection kept together.
void fitLastPage(const Packer& packer, const Packer& unturned, const ChartShapes& shapes,
                 const std::vector<std::uint32_t>& order, const PackOptions& options,
                 Atlas& atlas) {
  cropPages(shapes, atlas);
  const int pageSize = pageSide(options);
  const std::size_t last = atlas.pages.size() - 1;
  std::vector<std::uint32_t> mine;
  long long cells = 0;
  for (std::uint32_t i : order)
    if (atlas.placements[i].page == static_cast<int>(last)) {
      mine.push_back(i);
      cells += shapes.shape(0, i).halfGrownCells;
    }
  const glm::ivec2 cropped(atlas.pages[last].width, atlas.pages[last].height);
  const glm::ivec2 crop = withAspect(cropped, options.maxAspect, pageSize);
  atlas.pages[last] = PageSize{crop.x, crop.y};
  if (mine.size() > kChartsForFullSearch) {
    if (crop == cropped) return;
    // At maxAspect, the area of the crop, which held them at the full width, and a little more:
    // the first that holds them wins.
    const double a = options.maxAspect;
    const double side = std::sqrt(static_cast<double>(cropped.x) * cropped.y / a);
    std::vector<glm::ivec2> sizes;
    for (double f : {1.0, 1.0 + 1.0 / 32, 1.0 + 1.0 / 16}) {
      const int s = static_cast<int>(std::ceil(side * f));
      const int l = std::min(pageSize, static_cast<int>(std::ceil(a * s)));
      const glm::ivec2 d = cropped.x >= cropped.y ? glm::ivec2(l, s) : glm::ivec2(s, l);
      if (static_cast<long long>(d.x) * d.y < static_cast<long long>(crop.x) * crop.y &&
          d.x <= pageSize && d.y <= pageSize)
        sizes.push_back(d);
    }
    std::vector<ChartPlacement> placed;
    const std::size_t k = firstThatHolds(packer, mine, sizes, atlas.placements, placed);
    if (k == sizes.size()) return;
    const glm::ivec2 size = withAspect(glm::min(extentOnPage(shapes, mine, placed), sizes[k]),
                                       options.maxAspect, pageSize);
    for (std::uint32_t i : mine) {
      atlas.placements[i] = placed[i];
      atlas.placements[i].page = static_cast<int>(last);
    }
    atlas.pages[last] = PageSize{size.x, size.y};
    return;
  }
  const bool few = mine.size() <= kFewCharts;
  const std::vector<double> aspects = trialAspects(options.maxAspect, few);
  const int precision = few ? 128 : 64;
  const int half = options.padding / 2;
  auto area = [](glm::ivec2 d) { return static_cast<long long>(d.x) * d.y; };
  long long bestArea = area(crop);
  std::vector<ChartPlacement> best, placed;
  const std::vector<Trial> trials = trialOrders(shapes, mine);
  // The bisection in the first orders (one, or two for very few charts), with turns.
  // (trialOrders gives both of them to pages of kChartsForTwoOrders or fewer.)
  const std::size_t bisected =
      std::min<std::size_t>(trials.size(), mine.size() <= kChartsForTwoOrders ? 2 : 1);
  for (std::size_t t = 0; t < bisected; ++t) {
    const std::vector<std::uint32_t>& which = trials[t].order;
    for (double aspect : aspects) {
      const double a = std::abs(aspect);
      auto dims = [&](int side) {
        const int along = std::min(pageSize, static_cast<int>(std::ceil(a * side)));
        return aspect > 0 ? glm::ivec2(along, side) : glm::ivec2(side, along);
      };
      // From the side where the charts grown by half the padding would fill the page ...
      int lo = 1;
      while (lo < pageSize && area(dims(lo) + 2 * half) < cells) ++lo;
      // ... to the largest whose page is smaller than the best so far.
      int hi = lo;
      while (hi < pageSize && area(dims(hi + 1)) < bestArea) ++hi;
      if (area(dims(hi)) >= bestArea) continue;
      auto packs = [&](int side) {
        placed = atlas.placements;
        std::vector<Page> pages;
        return packer.packInto(pages, which, dims(side).x, dims(side).y, false, false, placed);
      };
      if (!packs(hi)) continue;
      std::vector<ChartPlacement> found = placed;
      glm::ivec2 size = dims(hi);
      // Bisection to within 1/precision of the side (each step a packing).
      while (hi - lo > std::max(0, hi / precision)) {
        const int mid = lo + (hi - lo) / 2;
        if (packs(mid)) {
          hi = mid;
          found = placed;
          size = dims(mid);
        } else {
          lo = mid + 1;
        }
      }
      size = withAspect(glm::min(extentOnPage(shapes, mine, found), size), options.maxAspect,
                        pageSize);
      if (area(size) < bestArea) {
        bestArea = area(size);
        best = std::move(found);
        atlas.pages[last] = PageSize{size.x, size.y};
      }
    }
  }
  if (mine.size() <= kChartsForManyOrders) {
    glm::ivec2 size(atlas.pages[last].width, atlas.pages[last].height);
    if (stripSearch(packer, unturned, shapes, trials, cells, options, atlas.placements, bestArea,
                    best, size))
      atlas.pages[last] = PageSize{size.x, size.y};
  }
  std::vector<ExtentPlacement> byExtent;
  glm::ivec2 size;
  const ExtentInput extent{
      mine,
      [&](int r, std::uint32_t i) {
        return r < shapes.orientations(i) ? &shapes.shape(r, i) : nullptr;
      },
      options.padding,
      kFillGapsBelow,
      pageSize,
      options.maxAspect,
      mine.size() <= kChartsForManyOrders ? kExtentSearchBudgetAfterStrips : kExtentSearchBudget};
  if (mine.size() <= kChartsForExtentSearch && extentSearch(extent, bestArea, byExtent, size)) {
    atlas.pages[last] = PageSize{size.x, size.y};
    best = atlas.placements;
    for (std::uint32_t i : mine) {
      best[i] = ChartPlacement{0, byExtent[i].at, (byExtent[i].quarterTurns & 1) != 0};
      const Bitmap& f = shapes.shape(0, i).footprint;
      if (byExtent[i].quarterTurns >= 2) turnHalfway(atlas.charts.charts[i], {f.width, f.height});
    }
  }
  if (best.empty()) return;
  for (std::uint32_t i : mine) {
    atlas.placements[i] = best[i];
    atlas.placements[i].page = static_cast<int>(last);
  }
}

// Final UVs in [0,1] of each page, for the triangles of every chart; hasUV[t] set for those.
void finalUVs(const Scene& scene, const ChartShapes& shapes, Atlas& atlas,
              std::vector<std::uint8_t>& hasUV) {
  const std::size_t n = scene.triangles.size();
  const std::vector<Chart>& all = atlas.charts.charts;
  atlas.uvs.cornerUVs.assign(3 * n, glm::vec2(0.0f));
  atlas.uvs.trianglePage.assign(n, 0);
  hasUV.assign(n, 0);
  // Charts have triangles of their own, so in parallel.
  tbb::parallel_for(std::size_t(0), all.size(), [&](std::size_t i) {
    const Chart& c = all[i];
    const ChartPlacement& pl = atlas.placements[i];
    const PageSize& page = atlas.pages[static_cast<std::size_t>(pl.page)];
    const float w =
        static_cast<float>(shapes.shape(0, static_cast<std::uint32_t>(i)).footprint.width);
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
}

// Degenerate triangles (those without UVs): each corner takes the UV its vertex has in a
// neighbouring chart, on that chart's page, so export adds no vertex for them.
void uvsOfDegenerateTriangles(const Scene& scene, const std::vector<std::uint8_t>& hasUV,
                              LightmapUVs& uvs) {
  const std::size_t n = scene.triangles.size();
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
    const int page = uvs.trianglePage[static_cast<std::size_t>(anchor / 3)];
    uvs.trianglePage[t] = page;
    for (int j = 0; j < 3; ++j) {
      const std::int64_t own = cornerOfVertex[scene.triangles[t][j]];
      const bool samePage = own >= 0 && uvs.trianglePage[static_cast<std::size_t>(own / 3)] == page;
      uvs.cornerUVs[3 * t + j] = uvs.cornerUVs[static_cast<std::size_t>(samePage ? own : anchor)];
    }
  }
}

}  // namespace

Atlas packCharts(const Scene& scene, Charts charts, const PackOptions& options) {
  checkPackOptions(options);
  const int pageSize = pageSide(options);
  // How thin an overlap a footprint leaves out (see footprintEps).
  const double eps = options.pow2 ? kCoverageEps : footprintEps(pageSize);
  Atlas atlas;
  prepareCharts(scene, charts, pageSize, eps, atlas);
  const std::vector<std::uint32_t> order = packingOrder(atlas.charts.charts, eps);
  ChartShapes shapes(atlas.charts.charts, order, eps, options);
  const Packer packer(shapes, options), unturned(shapes, options, false);

  std::vector<Page> pages;
  atlas.placements.assign(atlas.charts.charts.size(), ChartPlacement{});
  bool packed = false, fitted = false;
  if (!options.pow2 && order.size() > kChartsForFullSearch) {
    // Many charts, pages of any size: when they would take well under a page, they go straight
    // to one page about as wide as it would be tall once full, rather than to a full page first
    // and then again to a page of a better shape. Each chart's shapes are independent, so they
    // are made first, in parallel.
    tbb::parallel_for(0, tbb::this_task_arena::max_concurrency(), [&](int) {
      while (shapes.makeNext()) {
      }
    });
    long long cells = 0;
    for (std::uint32_t i : order) cells += shapes.shape(0, i).halfGrownCells;
    const double side = std::ceil(std::sqrt(static_cast<double>(cells) / kExpectedFill));
    if (side * side < kOnePageShare * pageSize * pageSize) {
      std::vector<ChartPlacement> placed = atlas.placements;
      fitted =
          packer.packInto(pages, order, static_cast<int>(side), pageSize, false, false, placed);
      if (fitted) {
        atlas.placements = std::move(placed);
        packed = true;
      } else {
        pages.clear();
      }
    }
  }
  // Shapes are made on one thread while the charts are placed on another.
  if (!fitted)
    tbb::parallel_invoke(
        [&] {
          while (shapes.makeNext()) {
          }
        },
        [&] {
          packed = packer.packInto(pages, order, pageSize, pageSize, true, true, atlas.placements);
        });
  if (!packed)
    throw PagesExceeded{
        fmt::format("the charts need more than {} pages of {}x{} at {} texels per "
                    "unit",
                    options.maxPages, pageSize, pageSize, charts.texelsPerUnit)};
  atlas.pages.assign(pages.size(), PageSize{pageSize, pageSize});
  if (fitted) {
    // Cropped to what it holds, no more elongated than maxAspect.
    cropPages(shapes, atlas);
    const glm::ivec2 size = withAspect(glm::ivec2(atlas.pages[0].width, atlas.pages[0].height),
                                       options.maxAspect, pageSize);
    atlas.pages[0] = PageSize{size.x, size.y};
  }
  pages.clear();

  if (options.pow2)
    shrinkLastPage(packer, shapes, order, pageSize, options.padding, options.maxAspect, atlas);
  else if (!fitted)
    fitLastPage(packer, unturned, shapes, order, options, atlas);

  std::vector<std::uint8_t> hasUV;
  finalUVs(scene, shapes, atlas, hasUV);
  uvsOfDegenerateTriangles(scene, hasUV, atlas.uvs);
  return atlas;
}

}  // namespace lightbake::packing

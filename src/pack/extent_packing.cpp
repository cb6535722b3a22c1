// The extent packing (extent_packing.h). Each chart's place is xatlas's bruteForce choice
// (Castaño, xatlas, PackCharts::findChartLocation_bruteForce): of every position where its
// grown footprint meets nothing, in each orientation, the one whose extent (the bounding
// rectangle of it and of what is placed) has the least max(w, h)^2 + w h; here generalized to
// a target aspect a by scaling w by 1/sqrt(a) and h by sqrt(a) inside the max, and with ties
// broken lowest then leftmost. Per row of the canvas, the leftmost fit is that row's best (the
// measure only grows with x), so the placement search (placement_search.h) finds it a row at a
// time, rows where the chart's largest inner rectangle does not fit passed over; the rows stop
// where even x = 0 could not beat the best so far.
#include "pack/extent_packing.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include "pack/bitmap.h"
#include "pack/page_masks.h"
#include "pack/placement_search.h"

namespace lightbake::packing {

namespace {

// The aspects (width : height) the measure aims at in each order, xatlas's square first; those
// past maxAspect left out.
constexpr double kAspects[] = {1.0, 1.5, 1.0 / 1.5, 2.0, 0.5};

// A chart's shapes by quarter turns (nullptr: not tried).
struct Oriented {
  const Shape* turns[4] = {nullptr, nullptr, nullptr, nullptr};
};

// The measure of an extent w x h: the longer of w / s and h s, squared, plus w h (s = sqrt of the
// target aspect; at s = 1 xatlas's max(w, h)^2 + w h).
struct Measure {
  double s = 1.0;
  double operator()(int w, int h) const {
    const double l = std::max(w / s, h * s);
    return l * l + static_cast<double>(w) * h;
  }
};

// The best place found for a chart so far.
struct Candidate {
  bool found = false;
  double measure = 0.0;
  glm::ivec2 at{0};
  int turns = 0;
  bool beatenBy(double m, glm::ivec2 p) const {
    return !found || m < measure || (m == measure && (p.y < at.y || (p.y == at.y && p.x < at.x)));
  }
};

long long area(glm::ivec2 d) {
  return static_cast<long long>(d.x) * d.y;
}

// `extent` with its shorter side grown until it is no more elongated than maxAspect.
glm::ivec2 withinAspect(glm::ivec2 extent, double maxAspect) {
  if (extent.x > maxAspect * extent.y) extent.y = static_cast<int>(std::ceil(extent.x / maxAspect));
  if (extent.y > maxAspect * extent.x) extent.x = static_cast<int>(std::ceil(extent.y / maxAspect));
  return extent;
}

// Into `best`, the place for shape s (turned `turns` quarters) on `page` with the least measure
// of the extent it would make, if less than best's (ties: lower, then further left).
void searchShape(Page& page, const Shape& s, int turns, int padding, glm::ivec2 extent,
                 const Measure& measure, Candidate& best, long long& tests) {
  const PageMasks& masks = page.masks;
  const int cw = s.footprint.width, ch = s.footprint.height;
  if (cw > masks.occupied.width || ch > masks.occupied.height) return;
  CandidateRows rows;
  if (s.rectWidth > 0)
    rows = CandidateRows{
        0, &page.rectangles.of(s.rectWidth, s.rectHeight, padding, masks.occupied.height),
        s.rectRow};
  std::optional<PlacementSearch> search;
  search.emplace(masks, s, padding, rows);
  while (!search->exhausted()) {
    const int y = search->row();
    // Nothing at this row or above it can do better than x = 0 here.
    const double least = measure(std::max(extent.x, cw), std::max(extent.y, y + ch));
    if (best.found && (least > best.measure || (least == best.measure && y > best.at.y))) return;
    glm::ivec2 at;
    ++tests;
    if (!search->test(at)) continue;
    const double m = measure(std::max(extent.x, at.x + cw), std::max(extent.y, at.y + ch));
    if (best.beatenBy(m, at)) best = Candidate{true, m, at, turns};
    rows.from = at.y + 1;
    search.emplace(masks, s, padding, rows);
  }
}

// Packs charts[order[0]], charts[order[1]], ... by the extent rule onto a canvas of `canvas`
// texels, their places into `placed`; false once one fits nowhere or the extent, grown to
// maxAspect, takes bestArea texels or more. `extent` then is how far they reach.
bool packOnce(const std::vector<Oriented>& charts, const std::vector<std::size_t>& order,
              int padding, int canvas, const Measure& measure, double maxAspect, long long bestArea,
              std::vector<Candidate>& placed, glm::ivec2& extent, long long& tests) {
  Page page{emptyPage(canvas, canvas, padding), RectangleCache{}};
  extent = glm::ivec2(0);
  for (std::size_t k : order) {
    Candidate best;
    for (int r = 0; r < 4; ++r)
      if (charts[k].turns[r])
        searchShape(page, *charts[k].turns[r], r, padding, extent, measure, best, tests);
    if (!best.found) return false;
    const Bitmap& f = charts[k].turns[best.turns]->footprint;
    occupy(page.masks, f, best.at, padding);
    extent = glm::max(extent, best.at + glm::ivec2(f.width, f.height));
    if (area(withinAspect(extent, maxAspect)) >= bestArea) return false;
    placed[k] = best;
  }
  return true;
}

// The orders tried (positions in `charts`): by perimeter (xatlas's), by height, as given (the
// packing order), by bounding area and by width, each descending with ties as given; repeats
// left out. xatlas's first, as the budget may stop the search after a few packings.
std::vector<std::vector<std::size_t>> ordersOf(const std::vector<Oriented>& charts) {
  std::vector<std::size_t> given(charts.size());
  std::iota(given.begin(), given.end(), std::size_t(0));
  std::vector<std::vector<std::size_t>> orders;
  auto add = [&](auto key) {
    std::vector<std::size_t> sorted = given;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
    if (std::find(orders.begin(), orders.end(), sorted) == orders.end()) orders.push_back(sorted);
  };
  auto foot = [&](std::size_t k) -> const Bitmap& { return charts[k].turns[0]->footprint; };
  add([&](std::size_t k) { return foot(k).width + foot(k).height; });
  add([&](std::size_t k) { return foot(k).height; });
  add([](std::size_t) { return 0; });
  add([&](std::size_t k) { return static_cast<long long>(foot(k).width) * foot(k).height; });
  add([&](std::size_t k) { return foot(k).width; });
  return orders;
}

}  // namespace

bool extentSearch(const ExtentInput& inp, long long& bestArea, std::vector<ExtentPlacement>& placed,
                  glm::ivec2& size) {
  // The shapes by quarter turns: the half turns made here, for charts that a quarter turn
  // changes (a half turn may still leave them as they were: then it is left out).
  std::vector<Oriented> charts(inp.mine.size());
  std::vector<Shape> made;
  made.reserve(2 * inp.mine.size());
  for (std::size_t k = 0; k < inp.mine.size(); ++k) {
    Oriented& o = charts[k];
    o.turns[0] = inp.shape(0, inp.mine[k]);
    o.turns[1] = inp.shape(1, inp.mine[k]);
    if (!o.turns[1]) continue;
    Bitmap half = rotated(o.turns[1]->footprint);
    if (half.width == o.turns[0]->footprint.width && half.bits == o.turns[0]->footprint.bits)
      continue;
    Bitmap threeQuarters = rotated(half);
    made.push_back(
        makeShape(std::move(half), inp.padding, inp.fillGapsBelow, o.turns[0]->halfGrownCells));
    o.turns[2] = &made.back();
    made.push_back(makeShape(std::move(threeQuarters), inp.padding, inp.fillGapsBelow,
                             o.turns[0]->halfGrownCells));
    o.turns[3] = &made.back();
  }
  const double maxAspect = inp.maxAspect;
  // A page smaller than bestArea within maxAspect has no side longer than this.
  const int canvas = static_cast<int>(std::min<double>(
      inp.pageSize, std::ceil(std::sqrt(static_cast<double>(bestArea) * maxAspect)) + 1));
  bool improved = false;
  std::vector<Candidate> trial(charts.size()), best;
  long long tests = 0;
  for (const std::vector<std::size_t>& order : ordersOf(charts))
    for (double aspect : kAspects) {
      if (std::max(aspect, 1.0 / aspect) > maxAspect || tests >= inp.budget) continue;
      glm::ivec2 extent;
      const bool packed = packOnce(charts, order, inp.padding, canvas, Measure{std::sqrt(aspect)},
                                   maxAspect, bestArea, trial, extent, tests);
      if (!packed) continue;
      const glm::ivec2 d = withinAspect(extent, maxAspect);
      if (d.x > inp.pageSize || d.y > inp.pageSize) continue;
      bestArea = area(d);
      best = trial;
      size = d;
      improved = true;
    }
  if (!improved) return false;
  const std::uint32_t ids = *std::max_element(inp.mine.begin(), inp.mine.end()) + 1;
  placed.assign(ids, ExtentPlacement{});
  for (std::size_t k = 0; k < charts.size(); ++k)
    placed[inp.mine[k]] = ExtentPlacement{best[k].at, best[k].turns};
  return true;
}

void turnHalfway(Chart& chart, glm::ivec2 footprint) {
  const glm::vec2 d(footprint);
  for (glm::vec2& uv : chart.uvs) uv = d - uv;
}

}  // namespace lightbake::packing

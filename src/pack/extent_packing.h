// The extent packing of a last page of few charts, after xatlas's bruteForce rule: each chart, in
// turn, goes where it (over every position and its four quarter turns) least grows the extent of
// what is already placed, so that the charts pack into a growing bound rather than into a strip
// of fixed width. One more candidate page for fitLastPage (pack_charts.cpp): the smallest wins.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/unwrap.h>

#include "pack/shape.h"

namespace lightbake::packing {

// Where the extent packing puts a chart: its offset and its quarter turns (0 to 3), each as
// bitmap.h's `rotated` turns a footprint. 1 is ChartPlacement::rotated; 2 and 3 are a half turn
// of the chart's UVs (turnHalfway), then ChartPlacement::rotated false and true.
struct ExtentPlacement {
  glm::ivec2 at{0};
  int quarterTurns = 0;
};

// What the extent packing takes: the last page's charts (ids, in packing order), the tested
// shape of each, unturned (0) and turned by a quarter (1; nullptr when turns are not allowed or
// the quarter turn changes nothing), and the page's limits.
struct ExtentInput {
  std::vector<std::uint32_t> mine;
  std::function<const Shape*(int quarterTurns, std::uint32_t id)> shape;
  int padding = 0;
  int fillGapsBelow = 1;  // as for the shapes given (see makeShape)
  int pageSize = 0;
  float maxAspect = 2.0f;
  // No packing starts once the packings so far have tested this many rows (in all).
  long long budget = 0;
};

// Packs inp.mine by the extent rule in a few orders and towards a few aspects; true when one
// packing, its extent grown to maxAspect, takes fewer texels than `bestArea`. The smallest (ties:
// the first tried) then is in `placed` (indexed by chart id, sized to the largest id + 1) and
// its page in `size`, and bestArea is its area. One after another: the same at any thread count.
bool extentSearch(const ExtentInput& inp, long long& bestArea, std::vector<ExtentPlacement>& placed,
                  glm::ivec2& size);

// Turns `chart`'s UVs half a turn within its footprint of `footprint` texels: (u, v) ->
// (w - u, h - v), as bitmap.h's `rotated` twice turns its footprint.
void turnHalfway(Chart& chart, glm::ivec2 footprint);

}  // namespace lightbake::packing

// A chart as the placement search tests it: its footprint (the texels it occupies, kept exact)
// and its tested shape, the footprint grown by the padding, each row as its runs, so that a
// page's run masks test a run at 64 columns at once.
#pragma once

#include <cstdint>
#include <vector>

#include "pack/bitmap.h"

namespace lightbake::packing {

struct Shape {
  Bitmap footprint;
  // Per row of the tested shape (footprint height + 2 x padding rows): its longest run's
  // length, 0 for an empty row.
  std::vector<int> requiredRun;
  // The runs of the grown rows, in the order a search tests them, each with its row, start,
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

// The shape of a chart with this footprint, `padding` texels from any other; gaps in its grown
// rows narrower than `fillGapsBelow` are filled (INT_MAX: every row one solid run).
// `halfGrownCells`, when not negative, is taken as the footprint's (that of the same footprint
// turned, which has as many), else counted.
Shape makeShape(Bitmap footprint, int padding, int fillGapsBelow, long long halfGrownCells = -1);

// A solid w x h rectangle's tested shape, for searches only (its footprint holds no bits, as it
// is never placed).
Shape rectangleShape(int w, int h, int padding);

}  // namespace lightbake::packing

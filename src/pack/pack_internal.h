// What the pack stage's files share, and the hooks its tests and benchmarks use; not part of
// the public API (include/lightbake/pack.h).
#pragma once

#include <string>

#include <lightbake/pack.h>

namespace lightbake::packing {

// Thrown by packCharts when the charts need more than PackOptions::maxPages pages; `message`
// names the pages and the density, not the file.
struct PagesExceeded {
  std::string message;
};

// Packs the charts as pack() does, without the fallback for too many pages: throws
// PagesExceeded then, OptionsError for options checkPackOptions refuses.
Atlas packCharts(const Scene& scene, Charts charts, const PackOptions& options);

// `density` rounded down to three significant digits, so that the density printed is the one
// tried.
double roundDown3(double density);

}  // namespace lightbake::packing

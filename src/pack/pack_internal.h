// What the pack stage's files share, and the hooks its tests and benchmarks use; not part of
// the public API (include/lightbake/pack.h).
#pragma once

#include <string>

#include <lightbake/pack.h>

namespace lightbake {

// The side of the pages pack makes: options.maxSize, or with pow2 the largest power of two
// within it.
int pageSide(const PackOptions& options);

// The smallest PackOptions::maxSize that pages with `padding` allow: a page side must exceed
// 4 x padding (and be at least 8), and with pow2 be a power of two.
int minimumMaxSize(int padding, bool pow2);

// The density fallback that unwrapAndPack runs (density.cpp): a density (texels per metre, three
// significant digits) at or below `from` at which unwrap(scene, unwrapOptions with it) then pack
// fit in options.maxPages pages, found as a rerun would: by unwrapping and packing, lowering it
// while they do not fit (a dozen tries at most). 0 when none of the tries fit.
float densityThatFits(const Scene& scene, UnwrapOptions unwrapOptions, const PackOptions& options,
                      float from);

}  // namespace lightbake

namespace lightbake::packing {

// Thrown by packCharts when the charts need more than PackOptions::maxPages pages; `message`
// names the pages and the density, not the file.
struct PagesExceeded {
  std::string message;
};

// Packs the charts as pack() does, without the fallback for too many pages: throws
// PagesExceeded then, OptionsError for options checkPackOptions refuses.
Atlas packCharts(const Scene& scene, Charts charts, const PackOptions& options);

}  // namespace lightbake::packing

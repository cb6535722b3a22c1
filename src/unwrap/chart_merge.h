// Chart merging (chart_merge.cpp): neighbouring charts of one object become one where an LSCM of
// their union keeps the bounds that every curved chart keeps.
//
// Contract: mergeNeighbourCharts takes the charts of a charts-mode unwrap (UVs in texels,
// chart-local), the adjacency they were grown over (objects' primitives joined) and the options;
// it replaces pairs of charts by their union where that passes, keeps every other chart as it
// was, in order, and rebuilds chartOfTriangle. Deterministic at any thread count.
#pragma once

#include <lightbake/scene.h>
#include <lightbake/unwrap.h>

#include "geometry/adjacency.h"

namespace lightbake {

void mergeNeighbourCharts(const Scene& scene, const Adjacency& adjacency,
                          const UnwrapOptions& options, Charts& charts);

}  // namespace lightbake

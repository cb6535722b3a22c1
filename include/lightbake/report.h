// What a run tells its user: report.json and debug images.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <lightbake/bake.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>

namespace lightbake {

// Seconds spent per phase, in the order they ran.
using PhaseTimes = std::vector<std::pair<std::string, double>>;

// report.json for an unwrap: charts, pages (width, height), utilization, density mean and
// coefficient of variation, stretch, seam length ratio, warnings, time per phase.
std::string unwrapReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                             const PhaseTimes& times);

// report.json for a bake: the unwrap's figures plus texels, rays by kind, rays per second, and
// (when `post` is given) the clean-up's figures as "post": invalid, refilled and dilated texels,
// seam edges and steps before and after stitching.
std::string bakeReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                           const BakeResult& baked, const PhaseTimes& times,
                           const PostStats* post = nullptr);

// A PNG of one page: each chart in its own colour over a checker of texel size; texels no
// chart covers stay dark.
std::vector<std::uint8_t> chartDebugPng(const Scene& scene, const Atlas& atlas, int page);

}  // namespace lightbake

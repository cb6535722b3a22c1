// What a run tells its user: report.json and debug images.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <lightbake/bake.h>
#include <lightbake/encode.h>
#include <lightbake/pack.h>

namespace lightbake {

// Seconds spent per phase, in the order they ran.
using PhaseTimes = std::vector<std::pair<std::string, double>>;

// report.json for an unwrap: charts, pages (width, height), utilization, density mean and
// coefficient of variation, stretch, seam length ratio, warnings, time per phase.
std::string unwrapReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                             const PhaseTimes& times);

// The light-map files a bake wrote, so that report.json says how to read them back.
struct LightmapFiles {
  std::vector<std::string> formats;  // of lightmap_<k>.* (and ao_<k>.*): "exr", "hdr"
  LightmapEncoding png;              // the PNGs in the .glb
  float intensity = 1.0f;            // their MOZ_lightmap intensity
  bool ambientOcclusion = false;     // ao_<k>.* and ao_<k>.png were written
};

// report.json for a bake: the unwrap's figures plus texels, rays by kind, rays per second, and
// with `files` a "lightmaps" section: formats, the PNG encoding, its parameters and formula.
std::string bakeReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                           const BakeResult& baked, const PhaseTimes& times,
                           const LightmapFiles* files = nullptr);

// A PNG of one page: each chart in its own colour over a checker of texel size; texels no
// chart covers stay dark.
std::vector<std::uint8_t> chartDebugPng(const Scene& scene, const Atlas& atlas, int page);

}  // namespace lightbake

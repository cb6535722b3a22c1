// The steps of cleanLightmaps, each in a file of its own.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/post.h>

namespace lightbake::post {

// One page with what the steps need per texel.
struct PageView {
  LightmapPage* page = nullptr;
  const TexelSamples* samples = nullptr;
  std::vector<std::int32_t> chart;  // chart of the texel's triangle; -1 where uncovered
  std::vector<std::uint8_t> valid;  // covered and not inside geometry
};

// Invalid covered texels of each chart take values from valid texels of the same chart.
std::uint64_t refillInvalid(std::vector<PageView>& pages);

// Edge-aware filter of sampledOverPi over valid texels, guided by position, normal and chart;
// irradianceOverPi keeps its exact part and takes the filtered sampled part (the noisy light:
// bounces, emitters, sky, soft shadows; "indirect" in the looser sense of the issue).
void denoiseIndirect(std::vector<PageView>& pages, const Atlas& atlas);

// Makes bilinear lookups agree along edges shared by two charts; fills the stats' seam figures.
void stitchSeams(const Scene& scene, const Atlas& atlas, std::vector<PageView>& pages, bool stitch,
                 PostStats& stats);

// Fills texels no chart covers from the nearest valid texel of the chart beside them.
std::uint64_t dilate(std::vector<PageView>& pages);

}  // namespace lightbake::post

#include <lightbake/report.h>

#include <nlohmann/json.hpp>

#include "core/image.h"
#include "geometry/coverage.h"

namespace lightbake {

namespace {

nlohmann::json unwrapReport(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                            const PhaseTimes& times) {
  nlohmann::json j;
  j["scene"] = scene.sourcePath;
  j["mode"] = atlas.charts.mode == UnwrapMode::Axis ? "axis" : "charts";
  j["texelsPerUnit"] = atlas.charts.texelsPerUnit;
  j["triangles"] = scene.triangles.size();
  j["degenerateTriangles"] = stats.degenerateTriangles;
  j["charts"] = stats.charts;
  j["pages"] = nlohmann::json::array();
  for (const PageSize& p : atlas.pages)
    j["pages"].push_back({{"width", p.width}, {"height", p.height}});
  j["utilization"] = stats.utilization;
  j["density"] = {{"meanTexelsPerUnit", stats.densityMean},
                  {"coefficientOfVariation", stats.densityCV}};
  j["stretch"] = {{"mean", stats.stretchMean}, {"max", stats.stretchMax}};
  j["seamLengthRatio"] = stats.seamLengthRatio;
  j["overlappingTexels"] = stats.overlappingTexels;
  j["paddingViolations"] = stats.paddingViolations;
  j["uvsOutside"] = stats.uvsOutside;
  j["degenerateUVs"] = stats.degenerateUVs;
  j["warnings"] = atlas.warnings;
  nlohmann::json t = nlohmann::json::object();
  for (const auto& [phase, seconds] : times) t[phase] = seconds;
  j["seconds"] = t;
  return j;
}

}  // namespace

std::string unwrapReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                             const PhaseTimes& times) {
  return unwrapReport(scene, atlas, stats, times).dump(2) + "\n";
}

std::string bakeReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                           const BakeResult& baked, const PhaseTimes& times,
                           const LightmapFiles* files, const PostStats* post) {
  nlohmann::json j = unwrapReport(scene, atlas, stats, times);
  const double rays = static_cast<double>(baked.stats.shadowRays + baked.stats.pathRays);
  j["bake"] = {{"texels", baked.stats.texels},
               {"samples", baked.stats.samples},
               {"supersample", baked.stats.supersample},
               {"unoccludedTexels", baked.stats.unoccludedTexels},
               {"rays", {{"shadow", baked.stats.shadowRays}, {"path", baked.stats.pathRays}}},
               {"raysPerSecond", baked.stats.seconds > 0 ? rays / baked.stats.seconds : 0.0},
               {"seconds", baked.stats.seconds}};
  for (const std::string& w : baked.warnings) j["warnings"].push_back(w);
  if (files) {
    const LightmapEncoding& e = files->png;
    nlohmann::json png = {{"encoding", pngEncodingName(e.encoding)},
                          {"scale", e.scale},
                          {"intensity", files->intensity},
                          {"dithered", e.encoding != PngEncoding::Rgbm}};
    switch (e.encoding) {
      case PngEncoding::Linear:
        png["decode"] = "E/pi = (c / 255) * scale";
        break;
      case PngEncoding::Srgb:
        png["decode"] = "E/pi = srgbToLinear(c / 255) * scale";
        break;
      case PngEncoding::Rgbm:
        png["rgbmRange"] = e.rgbmRange;
        png["decode"] = "E/pi = (c / 255) * (a / 255) * rgbmRange * scale";
        break;
    }
    j["lightmaps"] = {
        {"values", "E/pi (irradiance over pi), linear"}, {"formats", files->formats}, {"png", png}};
    if (files->ambientOcclusion) {
      std::vector<std::string> ao = files->formats;
      ao.push_back("png");
      j["ambientOcclusion"] = {{"values", "unoccluded fraction, linear 0..1"}, {"formats", ao}};
    }
  }
  if (post)
    j["post"] = {{"invalidTexels", post->invalidTexels},
                 {"refilledTexels", post->refilledTexels},
                 {"borrowedTexels", post->borrowedTexels},
                 {"dilatedTexels", post->dilatedTexels},
                 {"seams",
                  {{"edges", post->seamEdges},
                   {"stepMaxBefore", post->seamStepMaxBefore},
                   {"stepMeanBefore", post->seamStepMeanBefore},
                   {"stepMaxAfter", post->seamStepMaxAfter},
                   {"stepMeanAfter", post->seamStepMeanAfter}}}};
  return j.dump(2) + "\n";
}

std::vector<std::uint8_t> chartDebugPng(const Scene& scene, const Atlas& atlas, int page) {
  const PageSize size = atlas.pages.at(static_cast<std::size_t>(page));
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(size.width) * size.height * 3, 24);
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const std::int32_t chart = atlas.charts.chartOfTriangle[t];
    if (chart < 0 || atlas.uvs.trianglePage[t] != page || scene.triangleDegenerate[t]) continue;
    // A colour per chart from a hash, bright enough to read against the dark background.
    std::uint32_t h = static_cast<std::uint32_t>(chart) * 2654435761u;
    const std::uint8_t base[3] = {static_cast<std::uint8_t>(96 + (h & 127)),
                                  static_cast<std::uint8_t>(96 + ((h >> 8) & 127)),
                                  static_cast<std::uint8_t>(96 + ((h >> 16) & 127))};
    glm::vec2 q[3];
    for (int k = 0; k < 3; ++k)
      q[k] = atlas.uvs.cornerUVs[3 * t + k] * glm::vec2(size.width, size.height);
    forEachCoveredTexel(q, size.width, size.height, [&](int x, int y) {
      const bool odd = ((x + y) & 1) != 0;
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * size.width + x) * 3];
      for (int c = 0; c < 3; ++c) p[c] = odd ? static_cast<std::uint8_t>(base[c] * 3 / 4) : base[c];
    });
  }
  return encodePng(size.width, size.height, 3, rgb.data());
}

}  // namespace lightbake

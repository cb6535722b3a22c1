// report.json: what a run tells its user about the atlas, the bake and the clean-up, as figures
// a script can compare from run to run.
#include <nlohmann/json.hpp>

#include <lightbake/output.h>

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

}  // namespace lightbake

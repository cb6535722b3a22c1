// report.json: what a run tells its user about the atlas, the bake and the clean-up, as figures
// a script can compare from run to run.
#include <algorithm>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <lightbake/output.h>
#include <lightbake/version.h>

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
  j["hidden"] = {{"triangles", stats.hiddenTriangles}, {"area", stats.hiddenArea}};
  j["warnings"] = atlas.warnings;
  // Per-object flags (scene.h): only when some instance has one off, so that a scene without
  // any reports as before. Each instance: its name, node and mesh, and what it got.
  if (std::any_of(scene.instances.begin(), scene.instances.end(), [](const PrimitiveInstance& i) {
        return !i.castShadows || !i.receiveLightmap || !i.contributeGI || i.excluded;
      })) {
    nlohmann::json objects = nlohmann::json::array();
    std::size_t withLightmap = 0;
    for (const PrimitiveInstance& i : scene.instances) {
      withLightmap += i.receiveLightmap ? 1 : 0;
      objects.push_back({{"name", i.name},
                         {"node", i.node},
                         {"mesh", i.mesh},
                         {"primitive", i.primitive},
                         {"lightmap", i.receiveLightmap},
                         {"castShadows", i.castShadows},
                         {"contributeGI", i.contributeGI},
                         {"excluded", i.excluded}});
    }
    j["objects"] = {{"instances", scene.instances.size()},
                    {"withLightmap", withLightmap},
                    {"each", std::move(objects)}};
  }
  nlohmann::json t = nlohmann::json::object();
  for (const auto& [phase, seconds] : times) t[phase] = seconds;
  j["seconds"] = t;
  return j;
}

nlohmann::json settingsJson(const RunSettings& s, const char* pngEncoding) {
  nlohmann::json j;
  j["unwrap"] = {{"mode", s.unwrap.mode == UnwrapMode::Axis ? "axis" : "charts"},
                 {"texelsPerUnit", s.unwrap.texelsPerUnit},
                 {"texelsPerUnitAuto", s.autoDensity},
                 {"keepUv", s.keepUv},
                 {"contactCuts",
                  {{"enabled", s.contactCuts},
                   {"trianglesCut", s.cuts.trianglesCut},
                   {"trianglesAdded", s.cuts.trianglesAdded},
                   {"contactEdges", s.cuts.contactEdges},
                   {"hiddenPieces", s.cuts.hiddenPieces},
                   {"hiddenTriangles", s.cuts.hiddenTriangles},
                   {"hiddenArea", s.cuts.hiddenArea}}}};
  j["pack"] = {{"maxSize", s.pack.maxSize},
               {"pow2", s.pack.pow2},
               {"padding", s.pack.padding},
               {"maxPages", s.pack.maxPages}};
  if (!pngEncoding) return j;  // an unwrap: no bake
  const BakeOptions& b = s.bake;
  nlohmann::json sky;
  if (!s.skyFile.empty())
    sky = {{"map", s.skyFile}, {"scale", b.skyMapScale}};
  else
    sky = {{"radiance", {b.skyRadiance.r, b.skyRadiance.g, b.skyRadiance.b}}};
  j["bake"] = {{"samples", b.samples},
               {"supersample", b.supersample},
               {"bounces", b.bounces == kUnboundedBounces ? nlohmann::json("unbounded")
                                                          : nlohmann::json(b.bounces)},
               {"sky", sky},
               {"seed", b.seed},
               {"aoDistance", b.aoDistance},
               {"lightRadiusOverride", b.lightRadiusOverride},
               {"sunAngleOverrideDegrees", b.sunAngleOverrideDegrees},
               {"timeBudgetSeconds", b.timeBudgetSeconds},
               {"unocclude", b.unocclude},
               {"doubleSided", b.doubleSided == DoubleSided::Auto
                                   ? "auto"
                                   : (b.doubleSided == DoubleSided::Both ? "both" : "front")}};
  if (b.directional) j["bake"]["directional"] = "sh";  // absent: none, as before it existed
  if (b.shadowmask) j["bake"]["shadowmask"] = true;    // absent: off, likewise
  j["post"] = {{"backfaceTolerance", s.post.backfaceTolerance},
               {"denoise", s.post.denoise},
               {"stitchSeams", s.post.stitchSeams},
               {"dilate", s.post.dilate}};
  j["pngEncoding"] = pngEncoding;
  return j;
}

// The run as a whole (RunReport); `pngEncoding` null for an unwrap.
void addRun(nlohmann::json& j, const RunReport& run, const char* pngEncoding) {
  j["lightbakeVersion"] = kVersion;
  if (run.settings) j["settings"] = settingsJson(*run.settings, pngEncoding);
  if (run.totalSeconds >= 0) j["seconds"]["total"] = run.totalSeconds;
  if (run.probes) {
    const ProbeSet& p = *run.probes;
    j["probes"] = {{"file", "probes.json"}, {"count", p.probes.size()}, {"invalid", p.invalid},
                   {"spacing", p.spacing},  {"samples", p.samples},     {"rays", p.rays},
                   {"seconds", p.seconds}};
  }
  if (run.files.empty()) return;
  nlohmann::json files = nlohmann::json::array();
  for (const auto& [path, bytes] : run.files) files.push_back({{"path", path}, {"bytes", bytes}});
  files.push_back({{"path", "report.json"}});
  j["files"] = files;
}

}  // namespace

std::string unwrapReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                             const PhaseTimes& times, const RunReport& run) {
  nlohmann::json j = unwrapReport(scene, atlas, stats, times);
  addRun(j, run, nullptr);
  return j.dump(2) + "\n";
}

std::string bakeReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                           const BakeResult& baked, const PhaseTimes& times,
                           const LightmapFiles* files, const PostStats* post,
                           const RunReport& run) {
  nlohmann::json j = unwrapReport(scene, atlas, stats, times);
  const double rays = static_cast<double>(baked.stats.shadowRays + baked.stats.pathRays);
  const double paths = static_cast<double>(baked.stats.texels) * baked.stats.samples;
  j["bake"] = {
      {"texels", baked.stats.texels},
      {"samples", baked.stats.samples},
      {"supersample", baked.stats.supersample},
      // What light transport was used: "unbounded" (until Russian roulette ends the
      // path, bounceCap at most) or the bounces asked for; raysPerPath, the mean
      // closest-hit rays of a texel's path (bounces + 1 where none ends early), is what
      // the bounces cost.
      {"bounces", baked.stats.bounces == kUnboundedBounces ? nlohmann::json("unbounded")
                                                           : nlohmann::json(baked.stats.bounces)},
      {"bounceCap", baked.stats.bounceCap},
      {"raysPerPath", paths > 0 ? static_cast<double>(baked.stats.pathRays) / paths : 0.0},
      {"unoccludedTexels", baked.stats.unoccludedTexels},
      // Which side each double-sided chart holds: its back (auto), or a chart of its own for
      // each side (both: the back sides' charts).
      {"doubleSided",
       {{"charts", baked.stats.doubleSidedCharts},
        {"bakedFromBack", baked.stats.backCharts},
        {"backSideCharts", baked.stats.backSideCharts}}},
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
    if (files->directional)
      j["directional"] = {
          {"values",
           "r = M1 / M0 of the incoming radiance's luminance, world space, |r| <= 1 (SH L1 / L0 "
           "= sqrt(3) r)"},
          {"formats", files->formats},
          {"png", {{"decode", "r = 2 * c / 255 - 1 (RGB)"}}},
          {"reconstruction", "docs/ALGORITHMS.md, Directional light maps"}};
    if (files->shadowMask) {
      nlohmann::json channels = nlohmann::json::array();
      for (std::size_t c = 0; c < baked.shadowMaskLights.size(); ++c) {
        const Light& l = scene.lights[static_cast<std::size_t>(baked.shadowMaskLights[c])];
        channels.push_back({{"channel", c},
                            {"light", l.name},
                            {"node", l.sourceNode},
                            {"lightIndex", l.sourceLight}});
      }
      std::vector<std::string> names;
      for (std::size_t p = 0; p < baked.pages.size(); ++p)
        names.push_back(fmt::format("shadowmask_{}.png", p));
      j["shadowMask"] = {
          {"values",
           "per channel (R, G, B, A), the unoccluded fraction of that mixed light's direct light, "
           "linear 0..1 (c / 255); channels without a light are 1"},
          {"files", names},
          {"channels", channels},
          {"note",
           "the mixed lights' direct light is not in the light maps; their bounced light is"}};
    }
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
  addRun(j, run, files ? pngEncodingName(files->png.encoding) : "");
  return j.dump(2) + "\n";
}

}  // namespace lightbake

#include "commands.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>

#include <unistd.h>

#include <fmt/format.h>

#include "cli_util.h"
#include "exit_codes.h"
#include "farm_cli.h"
#include "progress.h"
#include "reference.h"

namespace lightbake::cli {
namespace {

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

// The library's warnings, with its option names said as flags.
void printWarnings(const std::string& file, const std::vector<std::string>& warnings) {
  for (const std::string& w : warnings)
    std::fprintf(stderr, "%s: warning: %s\n", file.c_str(), flagNames(w).c_str());
}

// The pack options' warnings are said even when the check then refuses them.
void checkPack(const PackOptions& pack) {
  std::vector<std::string> warnings;
  auto print = [&] {
    for (const std::string& w : warnings)
      std::fprintf(stderr, "lightbake: warning: %s\n", flagNames(w).c_str());
  };
  try {
    checkPackOptions(pack, &warnings);
  } catch (...) {
    print();
    throw;
  }
  print();
}

// Before a run that writes into `folder`: the temporaries of killed runs go, and a folder that
// cannot be written is refused before any work is spent.
void prepareOutputFolder(const std::filesystem::path& folder) {
  installInterruptHandlers();
  for (const std::filesystem::path& stale : removeStaleTemporaries(folder))
    std::fprintf(stderr, "lightbake: removed %s, left by a run that no longer runs\n",
                 stale.string().c_str());
  checkFolderWritable(folder);
}

// The folder of an output file.
std::filesystem::path folderOf(const std::string& file) {
  const std::filesystem::path parent = std::filesystem::path(file).parent_path();
  return parent.empty() ? std::filesystem::path(".") : parent;
}

struct Unwrapped {
  UnwrapOptions unwrap;  // as used: with the density that auto chose
  Scene scene;
  Atlas atlas;
  AtlasStats stats;
  ContactCuts cuts;
};

// Import, unwrap and pack (or the file's own TEXCOORD_1), measure: what `unwrap` and `bake`
// share. `bake`, for a bake: refused before the unwrap when it could not fit in memory.
Unwrapped loadAndUnwrap(const UnwrapArgs& a, Progress& progress, PhaseTimes& times,
                        const BakeOptions* bake = nullptr) {
  Unwrapped u;
  progress.begin("import");
  u.scene = loadScene(a.input, a.load);
  times.emplace_back("import", progress.end());
  throwIfInterrupted();
  printWarnings(u.scene.sourcePath, u.scene.warnings);
  // Refused now as well as when writing, so that no unwrap or bake is spent on a run that
  // cannot write.
  checkOutputFolder(u.scene, a.outputDir);
  u.unwrap = a.unwrap;
  if (a.autoDensity) u.unwrap.texelsPerUnit = defaultTexelsPerUnit(u.scene, a.pack);
  if (!a.keepUv && a.contactCuts) {
    progress.begin("contact cuts");
    u.cuts = cutAtContacts(u.scene, u.unwrap);
    times.emplace_back("contact cuts", progress.end());
    throwIfInterrupted();
  }
  if (!a.keepUv && bake && bake->doubleSided == DoubleSided::Both) splitDoubleSided(u.scene);
  if (bake && !a.keepUv) checkBakeFits(u.scene, u.unwrap, a.pack, *bake);
  if (a.keepUv) {
    // Measured as it is made (for its overlap warning): "pages from TEXCOORD_1" includes that.
    progress.begin("pages from TEXCOORD_1");
    u.atlas = atlasFromLightmapUVs(u.scene, u.unwrap.texelsPerUnit, a.pack, &u.stats);
    times.emplace_back("pages from TEXCOORD_1", progress.end());
  } else {
    UnwrapAndPackSeconds seconds;
    progress.begin("unwrap + pack");
    u.atlas = unwrapAndPack(u.scene, u.unwrap, a.pack, &seconds);
    progress.end();
    times.emplace_back("unwrap", seconds.unwrap);
    times.emplace_back("pack", seconds.pack);
    throwIfInterrupted();
    progress.begin("measure");
    u.stats = measureAtlas(u.scene, u.atlas, a.pack.padding);
    times.emplace_back("measure", progress.end());
  }
  printWarnings(u.scene.sourcePath, u.atlas.warnings);
  throwIfInterrupted();
  return u;
}

}  // namespace

// --sky L, --sky R G B, or --sky FILE (an equirectangular image, loaded into `skyMap`).
void setSky(const std::vector<std::string>& sky, BakeOptions& options, EnvironmentMap& skyMap) {
  if (sky.size() == 1 && !looksLikeSkyNumber(sky[0])) {
    skyMap = loadEnvironmentMap(sky[0]);
    options.skyMap = &skyMap;
    return;
  }
  if (sky.empty()) return;
  float rgb[3];
  for (std::size_t k = 0; k < sky.size(); ++k)
    if (!parseSkyNumber(sky[k], rgb[k]))
      throw Error(fmt::format("--sky: \"{}\" is not a finite non-negative number", sky[k]));
  options.skyRadiance = sky.size() == 1 ? glm::vec3(rgb[0]) : glm::vec3(rgb[0], rgb[1], rgb[2]);
}

namespace {

// The bake's passes: the live line's bar on a terminal, a line a pass elsewhere (a log).
std::function<void(const BakeProgress&)> progressPrinter(Progress& progress) {
  return [&progress](const BakeProgress& p) {
    const double share = static_cast<double>(p.samplesDone) / p.samplesWanted;
    const std::string samples = fmt::format("{}/{} samples", p.samplesDone, p.samplesWanted);
    if (progress.terminal()) {
      progress.update(share, samples);
    } else {
      const double eta = share > 0 ? p.seconds * (1.0 - share) / share : 0.0;
      std::fprintf(stderr, "baking: %s, %.1f s, ETA %.1f s\n", samples.c_str(), p.seconds, eta);
    }
  };
}

// --double-sided (CLI11 checked the name).
DoubleSided doubleSidedMode(const std::string& name) {
  return name == "front" ? DoubleSided::Front
                         : (name == "both" ? DoubleSided::Both : DoubleSided::Auto);
}

// The bake options as the flags give them, with the samples the bake will take.
BakeOptions bakeOptions(const BakeArgs& a, EnvironmentMap& skyMap, Progress& progress) {
  BakeOptions options = a.bake;
  options.memoryLimit = a.unwrap.load.memoryLimit;
  options.doubleSided = doubleSidedMode(a.doubleSided);
  options.directional = a.directional == "sh";
  setSky(a.sky, options, skyMap);
  const int samples = samplesPerTexel(options);
  if (samples != options.samples && !a.quiet)
    std::fprintf(stderr,
                 "note: --samples %d rounded up to %d, a multiple of %d (--supersample %d "
                 "squared)\n",
                 options.samples, samples, options.supersample * options.supersample,
                 options.supersample);
  options.samples = samples;
  // After each pass: the safe point where SIGINT or SIGTERM stops a bake.
  std::function<void(const BakeProgress&)> print;
  if (!a.quiet) print = progressPrinter(progress);
  options.progress = [print](const BakeProgress& p) {
    throwIfInterrupted();  // Progress clears its live line before a message below it
    if (print) print(p);
  };
  return options;
}

void printPostStats(const BakeResult& baked, const PostStats& post) {
  std::fprintf(stderr,
               "post: %llu samples moved out of geometry, %llu texels invalid (%llu refilled, "
               "%llu from touching charts), %zu seam edges (largest step %.2f%% -> %.2f%%)\n",
               static_cast<unsigned long long>(baked.stats.unoccludedTexels),
               static_cast<unsigned long long>(post.invalidTexels),
               static_cast<unsigned long long>(post.refilledTexels),
               static_cast<unsigned long long>(post.borrowedTexels), post.seamEdges,
               100.0 * post.seamStepMaxBefore, 100.0 * post.seamStepMaxAfter);
}

// --probes auto | grid SPACING | FILE as ProbeOptions (a file's points read).
ProbeOptions probeOptions(const BakeArgs& a) {
  ProbeOptions o;
  o.samples = a.probeSamples;
  const std::string& mode = a.probes[0];
  if (mode == "auto" && a.probes.size() == 1) return o;
  if (mode == "grid") {
    if (a.probes.size() != 2)
      throw OptionsError("ProbeOptions::spacing", "--probes grid takes a spacing in metres");
    o.placement = ProbePlacement::Grid;
    char* end = nullptr;
    o.spacing = std::strtof(a.probes[1].c_str(), &end);
    if (end == a.probes[1].c_str() || *end != '\0')
      throw OptionsError("ProbeOptions::spacing",
                         "--probes grid: '" + a.probes[1] + "' is not a number");
    return o;
  }
  if (a.probes.size() != 1)
    throw OptionsError("ProbeOptions::placement",
                       "--probes takes auto, grid SPACING or one points file");
  o.placement = ProbePlacement::Points;
  o.points = readProbePoints(mode);
  return o;
}

// The settings report.json says back.
RunSettings runSettings(const UnwrapArgs& a, const Unwrapped& u) {
  RunSettings s;
  s.unwrap = u.unwrap;
  s.autoDensity = a.autoDensity;
  s.pack = a.pack;
  s.keepUv = a.keepUv;
  s.contactCuts = a.contactCuts && !a.keepUv;
  s.cuts = u.cuts;
  return s;
}

bool stderrIsTerminal() {
  return ::isatty(::fileno(stderr)) != 0;
}

}  // namespace

int runInspect(const InspectArgs& a) {
  const Scene scene = loadScene(a.input, a.load);
  std::cout << (a.json ? describeSceneJson(scene) : describeScene(scene));
  if (a.json) printWarnings(scene.sourcePath, scene.warnings);
  return kSuccess;
}

int runConvert(const ConvertArgs& a) {
  prepareOutputFolder(folderOf(a.output));
  const Scene scene = loadScene(a.input, a.load);
  printWarnings(scene.sourcePath, scene.warnings);
  throwIfInterrupted();
  writeGltf(scene, a.output);
  std::fprintf(stderr, "wrote %s\n", a.output.c_str());
  return kSuccess;
}

int runUnwrap(const UnwrapArgs& a) {
  Progress progress(a.quiet, stderrIsTerminal());
  checkPack(a.pack);
  prepareOutputFolder(a.outputDir);
  PhaseTimes times;
  const Unwrapped u = loadAndUnwrap(a, progress, times);
  checkFolderWritable(a.outputDir, estimateUnwrapOutputBytes(u.atlas));
  const RunSettings settings = runSettings(a, u);
  OutputOptions where;
  where.folder = a.outputDir;
  where.runStart = progress.start();
  where.settings = &settings;
  progress.begin("write");
  const OutputFiles out = encodeUnwrapOutputs(u.scene, u.atlas, u.stats, where, times);
  writeOutputs(u.scene, out, throwIfInterrupted);
  progress.end();
  std::fprintf(stderr,
               "%zu charts on %zu pages, utilization %.1f%%, density CV %.4f, stretch %.4f; wrote "
               "%s, charts_*.png, report.json in %.2f s\n",
               u.stats.charts, u.stats.pages, 100.0 * u.stats.utilization, u.stats.densityCV,
               u.stats.stretchMean, out.scene.string().c_str(), progress.total());
  return kSuccess;
}

int runBake(const BakeArgs& a, const std::vector<BakeSums>* parts) {
  Progress progress(a.quiet, stderrIsTerminal());
  checkPack(a.unwrap.pack);
  if (a.sky.size() == 2)
    throw OptionsError("BakeOptions::skyRadiance", "--sky takes one value (grey) or three (R G B)");
  const Shard shard = shardOf(a);
  if (shard.count > 1 && a.bake.timeBudgetSeconds > 0)
    throw OptionsError("BakeOptions::timeBudgetSeconds",
                       "--time-budget cannot bound a shard (--shard): every shard must take all "
                       "its samples for the merge");
  if (!a.probes.empty() && (!a.shard.empty() || isFarmBake(a) || parts))
    throw OptionsError("ProbeOptions::placement",
                       "--probes cannot go with --shard, --checkpoint, --resume or merge yet");
  const ProbeOptions probes = a.probes.empty() ? ProbeOptions{} : probeOptions(a);
  prepareOutputFolder(a.unwrap.outputDir);
  PhaseTimes times;
  BakeOptions fit = a.bake;
  fit.memoryLimit = a.unwrap.load.memoryLimit;
  fit.doubleSided = doubleSidedMode(a.doubleSided);
  const Unwrapped u = loadAndUnwrap(a.unwrap, progress, times, &fit);
  BakeOutputOptions outputOptions;
  outputOptions.folder = a.unwrap.outputDir;
  parsePngEncoding(a.pngEncoding, outputOptions.pngEncoding);  // CLI11 checked the name
  outputOptions.exr = a.format == "exr" || a.format == "both";
  outputOptions.hdr = a.format == "hdr" || a.format == "both";
  if (a.shard.empty())
    checkFolderWritable(outputOptions.folder,
                        estimateBakeOutputBytes(u.atlas, outputOptions, a.bake.aoDistance > 0));
  EnvironmentMap skyMap;
  const BakeOptions options = bakeOptions(a, skyMap, progress);
  if (!a.shard.empty()) {
    progress.begin("bake shard " + a.shard);
    const std::filesystem::path part = bakeShardToFile(a, u.scene, u.atlas, options);
    progress.end();
    std::fprintf(stderr, "baked shard %s in %.2f s; wrote %s\n", a.shard.c_str(), progress.total(),
                 part.string().c_str());
    return kSuccess;
  }
  progress.begin(parts ? "merge" : "bake");
  BakeResult baked = parts ? mergeShards(u.scene, u.atlas, options, *parts, farmJob(a, u.scene))
                     : isFarmBake(a) ? bakeCheckpointed(a, u.scene, u.atlas, options)
                                     : bake(u.scene, u.atlas, options);
  times.emplace_back("bake", progress.end());
  printWarnings(a.unwrap.input, baked.warnings);
  if (!a.quiet && baked.stats.samples < options.samples)
    std::fprintf(stderr, "time budget spent: %d of %d samples per texel\n", baked.stats.samples,
                 options.samples);
  throwIfInterrupted();
  PostOptions post = a.post;
  post.progress = [&progress](const char* step) { progress.step(step); };
  progress.begin("clean-up");
  const PostStats postStats = cleanLightmaps(u.scene, u.atlas, baked, post);
  times.emplace_back("post", progress.end());
  if (!a.quiet) printPostStats(baked, postStats);
  throwIfInterrupted();
  ProbeSet probeSet;
  if (!a.probes.empty()) {
    progress.begin("probes");
    probeSet = bakeProbes(u.scene, probes, options);
    times.emplace_back("probes", progress.end());
    outputOptions.probes = &probeSet;
    if (!a.quiet)
      std::fprintf(stderr, "probes: %zu (%zu invalid, spacing %.3f m) in %.2f s\n",
                   probeSet.probes.size(), probeSet.invalid, probeSet.spacing, probeSet.seconds);
    throwIfInterrupted();
  }
  RunSettings settings = runSettings(a.unwrap, u);
  settings.bake = options;
  if (options.skyMap) settings.skyFile = a.sky[0];
  settings.post = a.post;
  outputOptions.runStart = progress.start();
  outputOptions.settings = &settings;
  progress.begin("encode + write");
  const OutputFiles out =
      encodeBakeOutputs(u.scene, u.atlas, u.stats, baked, &postStats, outputOptions, times);
  writeOutputs(u.scene, out, throwIfInterrupted);
  progress.end();
  std::fprintf(stderr,
               "baked %llu texels on %zu pages (%llu shadow + %llu path rays; bake %.2f s) in "
               "%.2f s; wrote %s, lightmap_*.%s%s%s%s, report.json\n",
               static_cast<unsigned long long>(baked.stats.texels), baked.pages.size(),
               static_cast<unsigned long long>(baked.stats.shadowRays),
               static_cast<unsigned long long>(baked.stats.pathRays), baked.stats.seconds,
               progress.total(), out.scene.string().c_str(),
               a.format == "both" ? "{exr,hdr}" : a.format.c_str(),
               options.directional ? ", directional_*" : "",
               out.lightmaps.shadowMask ? ", shadowmask_*.png" : "",
               a.probes.empty() ? "" : ", probes.json");
  return kSuccess;
}

namespace {

// --probe-points "x,y,z;...", or up to 27 of the valid probes spread over their order.
std::vector<glm::vec3> probeTestPoints(const RenderArgs& a, const ProbeSet& probes) {
  std::vector<glm::vec3> points;
  if (!a.probePoints.empty()) {
    std::size_t start = 0;
    while (start <= a.probePoints.size()) {
      const std::size_t end = std::min(a.probePoints.find(';', start), a.probePoints.size());
      const std::string item = a.probePoints.substr(start, end - start);
      glm::vec3 p;
      char tail = 0;
      if (!item.empty() && std::sscanf(item.c_str(), "%f,%f,%f%c", &p.x, &p.y, &p.z, &tail) != 3)
        throw OptionsError("--probe-points",
                           "--probe-points: '" + item + "' is not x,y,z (three numbers)");
      if (!item.empty()) points.push_back(p);
      start = end + 1;
    }
    return points;
  }
  std::vector<glm::vec3> valid;
  for (const Probe& p : probes.probes)
    if (p.valid) valid.push_back(p.position);
  constexpr std::size_t kMostSpheres = 27;
  const std::size_t step =
      std::max<std::size_t>(1, (valid.size() + kMostSpheres - 1) / kMostSpheres);
  for (std::size_t i = step / 2; i < valid.size(); i += step) points.push_back(valid[i]);
  return points;
}

void drawProbeTest(const RenderArgs& a, const Scene& scene, RenderResult& image) {
  const std::filesystem::path file =
      a.probesFile.empty() ? std::filesystem::path(a.input).parent_path() / "probes.json"
                           : std::filesystem::path(a.probesFile);
  const ProbeSet probes = readProbesJson(file);
  const std::vector<glm::vec3> points = probeTestPoints(a, probes);
  glm::vec3 lo, hi;
  scene.bounds(lo, hi);
  const float radius = a.probeRadius > 0 ? a.probeRadius : 0.02f * glm::length(hi - lo);
  constexpr float kSphereAlbedo = 0.8f;
  drawProbeSpheres(image, probes, points, radius, kSphereAlbedo, a.render.tone);
  std::fprintf(stderr,
               "render: %zu probe spheres (radius %.3f m) from %s (%zu probes, %zu invalid)\n",
               points.size(), radius, file.string().c_str(), probes.probes.size(), probes.invalid);
}

}  // namespace

int runRender(RenderArgs a) {
  static const std::map<std::string, RenderView> views{{"lit", RenderView::Lit},
                                                       {"lightmap", RenderView::Lightmap},
                                                       {"albedo", RenderView::Albedo},
                                                       {"charts", RenderView::Charts},
                                                       {"validity", RenderView::Validity}};
  a.render.view = views.at(a.show);
  if (a.size.empty())
    a.render.height = 0;  // from the camera's aspect ratio
  else
    parseImageSize(a.size, a.render.width, a.render.height);  // checked by CLI11
  if (a.exposure == "auto")
    a.render.autoExposure = true;
  else
    parseStops(a.exposure, a.render.exposure);  // checked by CLI11
  if (a.camera == "auto")
    a.render.autoCamera = true;
  else
    a.render.camera = a.camera;
  prepareOutputFolder(folderOf(a.output));
  Stopwatch clock;
  const Scene scene = loadScene(a.input, a.load);
  printWarnings(scene.sourcePath, scene.warnings);
  throwIfInterrupted();
  RenderResult image =
      a.reference.enabled ? renderReferenceImage(scene, a) : render(scene, a.render);
  if (a.probeTest) drawProbeTest(a, scene, image);
  throwIfInterrupted();
  printWarnings(scene.sourcePath, image.warnings);
  std::fprintf(stderr, "render: %s\n", image.cameraDescription.c_str());
  const bool toneMapped = a.render.view == RenderView::Lit || a.render.view == RenderView::Lightmap;
  if (toneMapped)
    std::fprintf(stderr, "render: exposure %+.2f EV%s, tone curve %s\n", image.exposure,
                 a.render.autoExposure ? " (auto)" : "", toneCurveName(a.render.tone));
  const bool exr = lowerExtension(a.output) == ".exr";
  const char* encoding = exr ? "linear half-float" : toneMapped ? "tone-mapped sRGB" : "sRGB";
  writeFileAtomic(a.output, exr ? encodeRenderExr(image) : encodeRenderPng(image));
  std::fprintf(stderr, "rendered %s (%dx%d, %s, %dx%d samples per pixel) in %.2f s; wrote %s\n",
               a.show.c_str(), image.width, image.height, encoding, a.render.supersample,
               a.render.supersample, clock.lap(), a.output.c_str());
  return kSuccess;
}

}  // namespace lightbake::cli

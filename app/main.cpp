// The `lightbake` command: a thin shell over the library. Exit codes: 0 success, 1 bad input,
// 2 bad usage.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <unistd.h>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <lightbake/lightbake.h>

namespace fs = std::filesystem;

namespace {

constexpr int kBadInput = 1;
constexpr int kBadUsage = 2;

void printWarnings(const lightbake::Scene& scene) {
  for (const std::string& w : scene.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", scene.sourcePath.c_str(), w.c_str());
}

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

// CLI11's own range checks print their bounds with %f (the largest double as 309 digits) and let
// nan and inf through to the library, where an inf light radius became an inf ray; these say in
// words what each option takes, and every floating-point option refuses non-finite values.
CLI::Validator wholeNumber(long long least, long long most = INT_MAX) {
  const std::string range = most == INT_MAX ? fmt::format("of at least {}", least)
                                            : fmt::format("from {} to {}", least, most);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (end == text.c_str() || *end != '\0' || errno == ERANGE || v < least || v > most)
          return fmt::format("must be a whole number {}, not \"{}\"", range, text);
        return {};
      },
      most == INT_MAX ? fmt::format("INT >= {}", least)
                      : fmt::format("INT in {}..{}", least, most));
}

enum class Bound { Positive, NonNegative };

// Finite as a float (1e39 is inf there) and positive or not negative, up to `most` when given.
CLI::Validator finiteNumber(Bound bound, double most = HUGE_VAL) {
  const std::string what = most < HUGE_VAL ? fmt::format("a finite number from 0 to {}", most)
                           : bound == Bound::Positive ? "a positive finite number"
                                                      : "a finite number, 0 or more";
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        char* end = nullptr;
        const float v = std::strtof(text.c_str(), &end);
        const bool ok = end != text.c_str() && *end == '\0' && std::isfinite(v) &&
                        (bound == Bound::Positive ? v > 0 : v >= 0) && v <= most;
        return ok ? std::string() : fmt::format("must be {}, not \"{}\"", what, text);
      },
      most < HUGE_VAL            ? fmt::format("NUMBER in [0, {}]", most)
      : bound == Bound::Positive ? "NUMBER > 0"
                                 : "NUMBER >= 0");
}

struct UnwrapArgs {
  std::string input, outputDir;
  lightbake::UnwrapOptions unwrap;
  lightbake::PackOptions pack;
  bool keepUv = false;  // bake the scene's own TEXCOORD_1 instead of unwrapping
};

void addUnwrapOptions(CLI::App* cmd, UnwrapArgs& a) {
  static const std::map<std::string, lightbake::UnwrapMode> modes{
      {"charts", lightbake::UnwrapMode::Charts}, {"axis", lightbake::UnwrapMode::Axis}};
  cmd->add_option("--unwrap", a.unwrap.mode,
                  "charts: planar groups on their own plane + LSCM (default); axis: world-axis "
                  "planar projection")
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case));
  cmd->add_option("--texels-per-unit", a.unwrap.texelsPerUnit, "texels per metre")
      ->check(finiteNumber(Bound::Positive))
      ->capture_default_str();
  cmd->add_option("--max-size", a.pack.maxSize, "largest page side in texels")
      ->check(wholeNumber(8, 16384))
      ->capture_default_str();
  cmd->add_flag("--pow2,!--no-pow2", a.pack.pow2, "page sides are powers of two (default on)");
  cmd->add_option("--padding", a.pack.padding, "empty texels between charts")
      ->check(wholeNumber(0))
      ->capture_default_str();
  cmd->add_option("--max-pages", a.pack.maxPages, "more pages than this is an error")
      ->check(wholeNumber(1))
      ->capture_default_str();
}

// --max-size and --padding together: pages are at most the largest power of two within
// --max-size (said, as it silently shrank a page before), and a page side must exceed 4 x padding
// (pack refuses less). False, with the message printed, when they do not fit.
bool checkPageOptions(const UnwrapArgs& a) {
  const int maxSize = a.pack.maxSize, padding = a.pack.padding;
  const int pageSize = lightbake::pageSide(a.pack);
  if (pageSize != maxSize)
    std::fprintf(stderr,
                 "lightbake: warning: --max-size %d is not a power of two: pages are at most "
                 "%d texels (--no-pow2 keeps %d)\n",
                 maxSize, pageSize, maxSize);
  if (4 * padding < pageSize) return true;
  const int least = lightbake::minimumMaxSize(padding, a.pack.pow2);
  const std::string raise =
      least <= 16384 ? fmt::format("use --max-size {} or more, or ", least) : std::string();
  std::fprintf(stderr,
               "lightbake: error: --padding %d does not fit pages of %d texels (a page side must "
               "exceed 4 x padding): %s--padding %d or less\n",
               padding, pageSize, raise.c_str(), (pageSize - 1) / 4);
  return false;
}

struct Unwrapped {
  lightbake::Scene scene;
  lightbake::Atlas atlas;
  lightbake::AtlasStats stats;
};

// Import, unwrap, pack, measure: what `unwrap` and `bake` share.
Unwrapped loadAndUnwrap(const UnwrapArgs& a, Stopwatch& clock, lightbake::PhaseTimes& times) {
  Unwrapped u;
  u.scene = lightbake::loadScene(a.input);
  times.emplace_back("import", clock.lap());
  printWarnings(u.scene);
  // Refused now as well as when writing (writeOutputs checks every file), so that no unwrap or
  // bake is spent on a run that cannot write.
  const fs::path dir(a.outputDir);
  lightbake::checkNotOverwritingInputs(
      u.scene, {dir / (fs::path(a.input).stem().string() + ".glb"), dir / "report.json"});
  if (a.keepUv) {
    u.atlas = lightbake::atlasFromLightmapUVs(u.scene, a.unwrap.texelsPerUnit, a.pack);
    times.emplace_back("pages from TEXCOORD_1", clock.lap());
  } else {
    lightbake::Charts charts;
    try {
      charts = lightbake::unwrap(u.scene, a.unwrap);
    } catch (const lightbake::Error& e) {  // unwrap knows the scene, not its file
      throw lightbake::Error(fmt::format("{}: {}", a.input, e.what()));
    }
    times.emplace_back("unwrap", clock.lap());
    try {
      u.atlas = lightbake::pack(u.scene, std::move(charts), a.pack);
    } catch (const lightbake::PagesExceededError& e) {
      // pack's density fits these charts scaled, but a rerun unwraps at it anew: name one that
      // fits the way the rerun will make them.
      const float fits = e.texelsPerUnit > 0 ? lightbake::densityThatFits(u.scene, a.unwrap, a.pack,
                                                                          e.texelsPerUnit)
                                             : 0.0f;
      if (fits > 0)
        throw lightbake::Error(fmt::format(
            "{}; --texels-per-unit {:.3g} fits (or raise --max-pages)", e.problem, fits));
      throw lightbake::Error(e.problem + "; lower --texels-per-unit or raise --max-pages");
    }
    times.emplace_back("pack", clock.lap());
  }
  for (const std::string& w : u.atlas.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", u.scene.sourcePath.c_str(), w.c_str());
  u.stats = lightbake::measureAtlas(u.scene, u.atlas, a.pack.padding);
  times.emplace_back("measure", clock.lap());
  // The file's own UVs may break what a packed atlas never does; say so (the bake goes on:
  // they are the user's to fix).
  if (a.keepUv && (u.stats.overlappingTexels > 0 || u.stats.paddingViolations > 0)) {
    u.atlas.warnings.push_back(fmt::format(
        "TEXCOORD_1 has {} texels covered by more than one chart and {} padding violations: "
        "light will bleed between them",
        u.stats.overlappingTexels, u.stats.paddingViolations));
    std::fprintf(stderr, "%s: warning: %s\n", u.scene.sourcePath.c_str(),
                 u.atlas.warnings.back().c_str());
  }
  return u;
}

// Writes one run's files as a set (writeFilesAtomic) into their folder, creating it: all appear
// or none, and a folder this created is removed again when the writes fail, so that a failed
// run leaves nothing behind. Refuses, before creating anything, a file that is one of the
// scene's inputs.
void writeOutputs(const lightbake::Scene& scene, const fs::path& dir,
                  const std::vector<lightbake::PendingFile>& files) {
  std::vector<fs::path> paths;
  for (const lightbake::PendingFile& file : files) paths.push_back(file.path);
  lightbake::checkNotOverwritingInputs(scene, paths);
  std::vector<fs::path> created;  // deepest first
  std::error_code ec;
  for (fs::path p = dir; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created.push_back(p);
    if (p == p.parent_path()) break;
  }
  auto removeCreated = [&] {
    std::error_code ignored;
    for (const fs::path& p : created) fs::remove(p, ignored);  // only if empty
  };
  fs::create_directories(dir, ec);
  if (ec) {
    removeCreated();
    throw lightbake::Error(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  }
  try {
    lightbake::writeFilesAtomic(files);
  } catch (...) {
    removeCreated();
    throw;
  }
}

// Files `prefix_<k>.<ext>` an earlier run wrote beyond this run's page count would be mistaken
// for this run's.
void removeStalePages(const fs::path& dir, const char* prefix, const char* ext, std::size_t pages) {
  std::error_code ec;
  for (std::size_t p = pages; fs::exists(dir / fmt::format("{}_{}.{}", prefix, p, ext)); ++p)
    fs::remove(dir / fmt::format("{}_{}.{}", prefix, p, ext), ec);
}

int runUnwrap(const UnwrapArgs& a) {
  Stopwatch clock;
  lightbake::PhaseTimes times;
  const Unwrapped u = loadAndUnwrap(a, clock, times);
  const fs::path dir(a.outputDir);
  const fs::path scenePath = dir / (fs::path(a.input).stem().string() + ".glb");
  lightbake::ExportOptions exportOptions;
  exportOptions.uvs = &u.atlas.uvs;
  for (const lightbake::PageSize& page : u.atlas.pages)
    exportOptions.pageSizes.emplace_back(page.width, page.height);
  std::vector<lightbake::PendingFile> files =
      lightbake::encodeGltf(u.scene, scenePath, exportOptions);
  for (std::size_t p = 0; p < u.atlas.pages.size(); ++p)
    files.push_back({dir / fmt::format("charts_{}.png", p),
                     lightbake::chartDebugPng(u.scene, u.atlas, static_cast<int>(p))});
  // "write" is the encoding: the report that records it is one of the files written.
  times.emplace_back("write", clock.lap());
  const std::string report = lightbake::unwrapReportJson(u.scene, u.atlas, u.stats, times);
  files.push_back({dir / "report.json", std::vector<std::uint8_t>(report.begin(), report.end())});
  writeOutputs(u.scene, dir, files);
  removeStalePages(dir, "charts", "png", u.atlas.pages.size());
  std::fprintf(stderr,
               "%zu charts on %zu pages, utilization %.1f%%, density CV %.4f, stretch %.4f; wrote "
               "%s, charts_*.png, report.json\n",
               u.stats.charts, u.stats.pages, 100.0 * u.stats.utilization, u.stats.densityCV,
               u.stats.stretchMean, scenePath.string().c_str());
  return 0;
}

// --sky values. One that looks like a number (a sign, digits, point, exponent, hex letters, or
// nan / inf) is taken as one and must be plain decimal, finite and non-negative, so that
// "-1" or "nan" is reported as a bad number rather than as a missing file; anything else
// ("4k_sky.hdr", "./1.hdr") names a file.
bool looksLikeSkyNumber(const std::string& text) {
  std::size_t i = text.size() > 0 && (text[0] == '+' || text[0] == '-') ? 1 : 0;
  std::string rest = text.substr(i);
  std::transform(rest.begin(), rest.end(), rest.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (rest.rfind("nan", 0) == 0 || rest.rfind("inf", 0) == 0) return true;
  if (rest.size() > 1 && rest[0] == '.') rest = rest.substr(1);
  return !rest.empty() && std::isdigit(static_cast<unsigned char>(rest[0])) &&
         rest.find_first_not_of("0123456789abcdefpx.+-") == std::string::npos;
}

// [+-]digits[.digits][e[+-]digits], finite as a float and not negative.
bool parseSkyNumber(const std::string& text, float& out) {
  std::size_t i = text.size() > 0 && (text[0] == '+' || text[0] == '-') ? 1 : 0;
  auto digits = [&] {
    const std::size_t from = i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    return i - from;
  };
  std::size_t mantissa = digits();
  if (i < text.size() && text[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  if (i != text.size()) return false;
  const double value = std::strtod(text.c_str(), nullptr);
  if (!(value >= 0.0 && value <= std::numeric_limits<float>::max())) return false;
  out = static_cast<float>(value);
  return true;
}

struct BakeArgs {
  UnwrapArgs unwrap;
  lightbake::BakeOptions bake;
  lightbake::PostOptions post;
  std::vector<std::string> sky;
  bool quiet = false;
  std::string format = "exr";          // lightmap_<k>.exr, .hdr or both
  std::string pngEncoding = "linear";  // of the PNGs in the .glb (encode.h)
};

int runBake(const BakeArgs& a) {
  Stopwatch clock;
  lightbake::PhaseTimes times;
  const Unwrapped u = loadAndUnwrap(a.unwrap, clock, times);
  lightbake::BakeOptions options = a.bake;
  // --sky L, --sky R G B, or --sky FILE (an equirectangular image).
  lightbake::EnvironmentMap skyMap;
  float rgb[3];
  if (a.sky.size() == 1 && !looksLikeSkyNumber(a.sky[0])) {
    skyMap = lightbake::loadEnvironmentMap(a.sky[0]);
    options.skyMap = &skyMap;
  } else if (!a.sky.empty()) {
    for (std::size_t k = 0; k < a.sky.size(); ++k)
      if (!parseSkyNumber(a.sky[k], rgb[k]))
        throw lightbake::Error(
            fmt::format("--sky: \"{}\" is not a finite non-negative number", a.sky[k]));
    options.skyRadiance = a.sky.size() == 1 ? glm::vec3(rgb[0]) : glm::vec3(rgb[0], rgb[1], rgb[2]);
  }
  // Sample s starts from sub-sample s mod N^2: a multiple of N^2 gives every sub-sample as many
  // paths, so each part of the texel weighs the same.
  const int subSamples = options.supersample * options.supersample;
  if (options.samples % subSamples != 0) {
    const int rounded = (options.samples / subSamples + 1) * subSamples;
    if (!a.quiet)
      std::fprintf(stderr,
                   "note: --samples %d rounded up to %d, a multiple of %d (--supersample %d "
                   "squared)\n",
                   options.samples, rounded, subSamples, options.supersample);
    options.samples = rounded;
  }
  if (!a.quiet) {
    const bool terminal = ::isatty(::fileno(stderr)) != 0;
    options.progress = [terminal](const lightbake::BakeProgress& p) {
      const double share = static_cast<double>(p.samplesDone) / p.samplesWanted;
      const double eta = share > 0 ? p.seconds * (1.0 - share) / share : 0.0;
      if (terminal) {
        const int filled = static_cast<int>(share * 30.0 + 0.5);
        std::fprintf(stderr, "\rbaking [%-30s] %3.0f%%  %d/%d samples  %.1f s, ETA %.1f s ",
                     std::string(static_cast<std::size_t>(filled), '#').c_str(), 100.0 * share,
                     p.samplesDone, p.samplesWanted, p.seconds, eta);
        if (p.samplesDone >= p.samplesWanted) std::fputc('\n', stderr);
      } else {
        std::fprintf(stderr, "baking: %d/%d samples, %.1f s, ETA %.1f s\n", p.samplesDone,
                     p.samplesWanted, p.seconds, eta);
      }
    };
  }
  lightbake::BakeResult baked = lightbake::bake(u.scene, u.atlas, options);
  for (const std::string& w : baked.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", a.unwrap.input.c_str(), w.c_str());
  if (!a.quiet && baked.stats.samples < options.samples)
    std::fprintf(stderr, "\ntime budget spent: %d of %d samples per texel\n", baked.stats.samples,
                 options.samples);
  times.emplace_back("bake", clock.lap());
  const lightbake::PostStats post = lightbake::cleanLightmaps(u.scene, u.atlas, baked, a.post);
  times.emplace_back("post", clock.lap());
  if (!a.quiet)
    std::fprintf(stderr,
                 "post: %llu samples moved out of geometry, %llu texels invalid (%llu refilled, "
                 "%llu from touching charts), %zu seam edges (largest step %.2f%% -> %.2f%%)\n",
                 static_cast<unsigned long long>(baked.stats.unoccludedTexels),
                 static_cast<unsigned long long>(post.invalidTexels),
                 static_cast<unsigned long long>(post.refilledTexels),
                 static_cast<unsigned long long>(post.borrowedTexels), post.seamEdges,
                 100.0 * post.seamStepMaxBefore, 100.0 * post.seamStepMaxAfter);

  const fs::path dir(a.unwrap.outputDir);
  const std::string stem = fs::path(a.unwrap.input).stem().string();
  std::vector<const std::vector<glm::vec3>*> values;
  for (const lightbake::LightmapPage& page : baked.pages) values.push_back(&page.irradianceOverPi);
  lightbake::PngEncoding pngEncoding = lightbake::PngEncoding::Linear;
  lightbake::parsePngEncoding(a.pngEncoding, pngEncoding);  // CLI11 checked the name
  lightbake::LightmapFiles files;
  files.png = lightbake::chooseLightmapEncoding(pngEncoding, values);
  files.intensity = lightbake::lightmapIntensity(files.png);
  files.ambientOcclusion = options.aoDistance > 0;
  for (const char* format : {"exr", "hdr"})
    if (a.format == format || a.format == "both") files.formats.emplace_back(format);
  auto encodeFloat = [](const std::string& format, int width, int height,
                        const std::vector<glm::vec3>& rgb) {
    return format == "exr" ? lightbake::encodeExrHalf(width, height, rgb)
                           : lightbake::encodeRadianceHdr(width, height, rgb);
  };
  lightbake::ExportOptions exportOptions;
  exportOptions.uvs = &u.atlas.uvs;
  exportOptions.lightmapEncoding = files.png;
  exportOptions.lightmapIntensity = files.intensity;
  for (const lightbake::PageSize& page : u.atlas.pages)
    exportOptions.pageSizes.emplace_back(page.width, page.height);
  // Every file of the run, encoded before any is written, so that they appear as one set.
  std::vector<lightbake::PendingFile> out;
  const std::size_t pages = baked.pages.size();
  for (std::size_t p = 0; p < pages; ++p) {
    const lightbake::LightmapPage& page = baked.pages[p];
    exportOptions.pagePngs.push_back(lightbake::encodeLightmapPng(
        page.width, page.height, page.irradianceOverPi, files.png, static_cast<int>(p)));
    for (const std::string& format : files.formats)
      out.push_back({dir / fmt::format("lightmap_{}.{}", p, format),
                     encodeFloat(format, page.width, page.height, page.irradianceOverPi)});
    if (!files.ambientOcclusion) continue;
    std::vector<glm::vec3> grey(page.ambientOcclusion.size());
    for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = glm::vec3(page.ambientOcclusion[i]);
    for (const std::string& format : files.formats)
      out.push_back({dir / fmt::format("ao_{}.{}", p, format),
                     encodeFloat(format, page.width, page.height, grey)});
    out.push_back({dir / fmt::format("ao_{}.png", p),
                   lightbake::encodeUnitGreyPng(page.width, page.height, page.ambientOcclusion,
                                                static_cast<int>(p))});
  }
  // Validity masks, for `render --show validity`, once the clean-up step has marked the texels.
  if (std::all_of(baked.pages.begin(), baked.pages.end(),
                  [](const lightbake::LightmapPage& page) { return !page.valid.empty(); }))
    for (const lightbake::LightmapPage& page : baked.pages)
      exportOptions.pageValidityPngs.push_back(
          lightbake::encodeValidityPng(page.width, page.height, page.covered, page.valid));
  const fs::path scenePath = dir / (stem + ".glb");
  // The scene first: writeFilesAtomic renames it last, once its light maps are in place.
  std::vector<lightbake::PendingFile> sceneFiles =
      lightbake::encodeGltf(u.scene, scenePath, exportOptions);
  out.insert(out.begin(), std::make_move_iterator(sceneFiles.begin()),
             std::make_move_iterator(sceneFiles.end()));
  // "write" is the encoding: the report that records it is one of the files written.
  times.emplace_back("write", clock.lap());
  const std::string report =
      lightbake::bakeReportJson(u.scene, u.atlas, u.stats, baked, times, &files, &post);
  out.push_back({dir / "report.json", std::vector<std::uint8_t>(report.begin(), report.end())});
  writeOutputs(u.scene, dir, out);
  // A format not written this time must not leave an earlier run's pages looking current; only
  // once this run's files are in place, so that a failed run changes nothing.
  for (const char* format : {"exr", "hdr"}) {
    const bool written =
        std::find(files.formats.begin(), files.formats.end(), format) != files.formats.end();
    removeStalePages(dir, "lightmap", format, written ? pages : 0);
    removeStalePages(dir, "ao", format, written && files.ambientOcclusion ? pages : 0);
  }
  removeStalePages(dir, "ao", "png", files.ambientOcclusion ? pages : 0);
  std::fprintf(stderr,
               "baked %llu texels on %zu pages (%llu shadow + %llu path rays) in %.2f s; wrote %s, "
               "lightmap_*.%s, report.json\n",
               static_cast<unsigned long long>(baked.stats.texels), baked.pages.size(),
               static_cast<unsigned long long>(baked.stats.shadowRays),
               static_cast<unsigned long long>(baked.stats.pathRays), baked.stats.seconds,
               scenePath.string().c_str(), a.format == "both" ? "{exr,hdr}" : a.format.c_str());
  return 0;
}

struct RenderArgs {
  std::string input, output, camera, size, show = "lit", exposure = "0";
  lightbake::RenderOptions render;
};

bool parseStops(const std::string& text, float& stops) {
  char* end = nullptr;
  stops = std::strtof(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(stops) && std::abs(stops) <= 64;
}

std::string lowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

int runRender(RenderArgs a) {
  static const std::map<std::string, lightbake::RenderView> views{
      {"lit", lightbake::RenderView::Lit},
      {"lightmap", lightbake::RenderView::Lightmap},
      {"albedo", lightbake::RenderView::Albedo},
      {"charts", lightbake::RenderView::Charts},
      {"validity", lightbake::RenderView::Validity}};
  a.render.view = views.at(a.show);
  if (a.size.empty()) {
    a.render.height = 0;  // from the camera's aspect ratio
  } else {
    lightbake::parseImageSize(a.size, a.render.width, a.render.height);  // checked by CLI11
  }
  if (a.exposure == "auto")
    a.render.autoExposure = true;
  else
    parseStops(a.exposure, a.render.exposure);  // checked by CLI11
  if (a.camera == "auto")
    a.render.autoCamera = true;
  else
    a.render.camera = a.camera;
  Stopwatch clock;
  const lightbake::Scene scene = lightbake::loadScene(a.input);
  printWarnings(scene);
  const lightbake::RenderResult image = lightbake::render(scene, a.render);
  for (const std::string& w : image.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", scene.sourcePath.c_str(), w.c_str());
  std::fprintf(stderr, "render: %s\n", image.cameraDescription.c_str());
  const bool toneMapped = a.render.view == lightbake::RenderView::Lit ||
                          a.render.view == lightbake::RenderView::Lightmap;
  if (toneMapped)
    std::fprintf(stderr, "render: exposure %+.2f EV%s\n", image.exposure,
                 a.render.autoExposure ? " (auto)" : "");
  const bool exr = lowerExtension(a.output) == ".exr";
  const char* encoding = exr ? "linear half-float" : toneMapped ? "tone-mapped sRGB" : "sRGB";
  lightbake::writeFileAtomic(
      a.output, exr ? lightbake::encodeRenderExr(image) : lightbake::encodeRenderPng(image));
  std::fprintf(stderr, "rendered %s (%dx%d, %s, %dx%d samples per pixel) in %.2f s; wrote %s\n",
               a.show.c_str(), image.width, image.height, encoding, a.render.supersample,
               a.render.supersample, clock.lap(), a.output.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lightbake: bakes static lighting into light maps"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "lightbake 0.1.0");

  std::string inspectFile;
  bool inspectJson = false;
  CLI::App* inspect = app.add_subcommand("inspect", "Print what a scene holds");
  inspect->add_option("FILE", inspectFile, "scene (.gltf, .glb, .obj)")->required();
  inspect->add_flag("--json", inspectJson, "print JSON instead of text");

  std::string convertFile, convertOut;
  CLI::App* convert = app.add_subcommand(
      "convert", "Write a scene back as .glb or .gltf (lossless round trip; OBJ becomes glTF)");
  convert->add_option("FILE", convertFile, "scene (.gltf, .glb, .obj)")->required();
  convert->add_option("-o,--output", convertOut, "output .glb or .gltf")->required();

  UnwrapArgs unwrapArgs;
  CLI::App* unwrap =
      app.add_subcommand("unwrap", "Make light-map UVs (TEXCOORD_1) and pack them into pages");
  unwrap->add_option("FILE", unwrapArgs.input, "scene (.gltf, .glb, .obj)")->required();
  unwrap->add_option("-o,--output", unwrapArgs.outputDir, "output folder")->required();
  addUnwrapOptions(unwrap, unwrapArgs);

  BakeArgs bakeArgs;
  bakeArgs.unwrap.unwrap.texelsPerUnit = 16.0f;
  CLI::App* bakeCommand =
      app.add_subcommand("bake", "Unwrap, then bake light maps (E/pi, linear) by ray tracing");
  bakeCommand->add_option("FILE", bakeArgs.unwrap.input, "scene (.gltf, .glb, .obj)")->required();
  bakeCommand->add_option("-o,--output", bakeArgs.unwrap.outputDir, "output folder")->required();
  addUnwrapOptions(bakeCommand, bakeArgs.unwrap);
  bakeCommand->add_flag("--keep-uv", bakeArgs.unwrap.keepUv,
                        "bake the scene's own light-map UVs (TEXCOORD_1) instead of unwrapping; "
                        "pages as recorded by an earlier lightbake run, else sized by "
                        "--texels-per-unit");
  bakeCommand->add_option("--samples", bakeArgs.bake.samples, "paths per texel")
      ->check(wholeNumber(1))
      ->capture_default_str();
  bakeCommand
      ->add_option("--supersample", bakeArgs.bake.supersample,
                   "N x N sample points spread over each texel (1-8): shadow edges anti-alias; "
                   "--samples is rounded up to a multiple of N^2, and lights without a size cost "
                   "N^2 shadow rays a texel")
      ->check(wholeNumber(1, 8))
      ->capture_default_str();
  bakeCommand
      ->add_option("--bounces", bakeArgs.bake.bounces,
                   "indirect bounces after direct light (0: direct only)")
      ->check(wholeNumber(0))
      ->capture_default_str();
  bakeCommand
      ->add_option("--sky", bakeArgs.sky,
                   "sky: constant radiance L or R G B, or an equirectangular image (.hdr)")
      ->expected(1, 3)
      ->check([](const std::string& text) {
        float value = 0.0f;
        return !looksLikeSkyNumber(text) || parseSkyNumber(text, value)
                   ? std::string()
                   : "\"" + text + "\" is not a finite non-negative decimal number";
      });
  bakeCommand
      ->add_option("--ao", bakeArgs.bake.aoDistance,
                   "also bake ambient occlusion within this distance (metres) to ao_<k>.exr "
                   "(or .hdr, as --format) and ao_<k>.png")
      ->check(finiteNumber(Bound::Positive));
  bakeCommand
      ->add_option("--light-radius", bakeArgs.bake.lightRadiusOverride,
                   "soft shadows: radius of every point and spot light (metres), replacing "
                   "extras.lightbake.radius")
      ->check(finiteNumber(Bound::NonNegative));
  bakeCommand
      ->add_option("--sun-angle", bakeArgs.bake.sunAngleOverrideDegrees,
                   "soft shadows: angular diameter of every directional light (degrees), "
                   "replacing extras.lightbake.angularDiameter")
      ->check(finiteNumber(Bound::NonNegative, 90));
  bakeCommand
      ->add_option("--time-budget", bakeArgs.bake.timeBudgetSeconds,
                   "stop after the pass that spends this many seconds")
      ->check(finiteNumber(Bound::Positive));
  bakeCommand
      ->add_option("--format", bakeArgs.format,
                   "light-map files beside the scene: exr (half float), hdr (Radiance RGBE) or "
                   "both; E/pi, linear")
      ->capture_default_str()
      ->check(CLI::IsMember({"exr", "hdr", "both"}));
  bakeCommand
      ->add_option("--png-encoding", bakeArgs.pngEncoding,
                   "light maps in the .glb: linear (texel x intensity = E), srgb (sRGB curve) "
                   "or rgbm (RGB x A x 16, linear); see README")
      ->capture_default_str()
      ->check(CLI::IsMember({"linear", "srgb", "rgbm"}));
  bakeCommand
      ->add_option("--backface-tolerance", bakeArgs.post.backfaceTolerance,
                   "a texel whose rays see more than this fraction of back faces is inside "
                   "geometry: invalid, refilled from its chart")
      ->check(finiteNumber(Bound::NonNegative, 1))
      ->capture_default_str();
  static const std::map<std::string, bool> onOff{{"on", true}, {"off", false}};
  bakeCommand
      ->add_option("--denoise", bakeArgs.post.denoise,
                   "on|off: edge-aware filter on the sampled (noisy) light; lights without a size "
                   "stay sharp (default on)")
      ->transform(CLI::CheckedTransformer(onOff, CLI::ignore_case));
  bakeCommand->add_flag("!--no-stitch", bakeArgs.post.stitchSeams,
                        "leave light steps across chart seams as baked");
  bakeCommand->add_flag("!--no-unocclude", bakeArgs.bake.unocclude,
                        "leave texel samples inside geometry where they are (they are refilled)");
  bakeCommand->add_flag("--quiet", bakeArgs.quiet, "no progress on stderr");
  bakeCommand->add_option("--seed", bakeArgs.bake.seed, "random seed")->capture_default_str();
  bakeCommand->add_option("--threads", bakeArgs.bake.threads, "0: all cores")
      ->check(wholeNumber(0));

  RenderArgs renderArgs;
  CLI::App* renderCommand = app.add_subcommand(
      "render", "Draw a baked scene as a real-time engine would (light map x albedo + emission)");
  renderCommand->add_option("FILE", renderArgs.input, "baked scene (.glb, .gltf)")->required();
  renderCommand
      ->add_option("-o,--output", renderArgs.output,
                   "image: .png (tone-mapped sRGB) or .exr (linear radiance)")
      ->required()
      ->check([](const std::string& path) {
        const std::string ext = lowerExtension(path);
        return ext == ".png" || ext == ".exr" ? std::string()
                                              : std::string("the output must end in .png or .exr");
      });
  renderCommand->add_option("--camera", renderArgs.camera,
                            "glTF camera by name (default: the first); auto: one framing the "
                            "scene (the default when the file has none)");
  renderCommand
      ->add_option("--size", renderArgs.size,
                   "WIDTHxHEIGHT (default 1024 wide, high as the camera's aspect ratio or 4:3)")
      ->check([](const std::string& text) {
        int w = 0, h = 0;
        return lightbake::parseImageSize(text, w, h)
                   ? std::string()
                   : "\"" + text + "\" is not WIDTHxHEIGHT with each in 1..16384";
      });
  renderCommand
      ->add_option("--show", renderArgs.show, "lit (default), lightmap, albedo, charts or validity")
      ->check(CLI::IsMember({"lit", "lightmap", "albedo", "charts", "validity"}));
  renderCommand
      ->add_option("--exposure", renderArgs.exposure,
                   "stops of exposure before the tone curve (lit and lightmap; default 0), or "
                   "auto: the log-average luminance shows as mid grey")
      ->check([](const std::string& text) {
        float stops = 0.0f;
        return text == "auto" || parseStops(text, stops)
                   ? std::string()
                   : "must be auto or a number of stops from -64 to 64, not \"" + text + "\"";
      });
  renderCommand
      ->add_option("--supersample", renderArgs.render.supersample,
                   "samples per pixel along each axis")
      ->check(wholeNumber(1, 8))
      ->capture_default_str();
  renderCommand->add_option("--threads", renderArgs.render.threads, "0: all cores")
      ->check(wholeNumber(0));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kBadUsage;
  }

  try {
    if (*inspect) {
      const lightbake::Scene scene = lightbake::loadScene(inspectFile);
      std::cout << (inspectJson ? lightbake::describeSceneJson(scene)
                                : lightbake::describeScene(scene));
      if (inspectJson) printWarnings(scene);
    } else if (*convert) {
      const lightbake::Scene scene = lightbake::loadScene(convertFile);
      printWarnings(scene);
      lightbake::writeGltf(scene, convertOut);
      std::fprintf(stderr, "wrote %s\n", convertOut.c_str());
    } else if (*unwrap) {
      if (!checkPageOptions(unwrapArgs)) return kBadUsage;
      return runUnwrap(unwrapArgs);
    } else if (*bakeCommand) {
      if (!checkPageOptions(bakeArgs.unwrap)) return kBadUsage;
      if (bakeArgs.sky.size() == 2)
        throw lightbake::Error("--sky takes one value (grey) or three (R G B)");
      return runBake(bakeArgs);
    } else if (*renderCommand) {
      return runRender(renderArgs);
    }
  } catch (const lightbake::Error& e) {
    std::fprintf(stderr, "lightbake: error: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lightbake: internal error: %s\n", e.what());
    return kBadInput;
  }
  return 0;
}

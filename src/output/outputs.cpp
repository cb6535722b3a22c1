// The output set of a run (output.h): which files an unwrap or a bake writes, what goes in each,
// and writing them so that they appear together or not at all.
#include <algorithm>
#include <chrono>
#include <iterator>

#include <fmt/format.h>

#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/output.h>

#include "core/check.h"

namespace lightbake {
namespace fs = std::filesystem;

namespace {

// Measures the encoding, which report.json records as "write": the report is one of the files
// it times, so the time ends where the report is made.
class EncodeClock {
 public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

fs::path scenePathIn(const fs::path& folder, const std::string& sceneName, const Scene& scene) {
  const std::string name =
      sceneName.empty() ? fs::path(scene.sourcePath).stem().string() : sceneName;
  return folder / (name + ".glb");
}

PendingFile textFile(const fs::path& path, const std::string& text) {
  return {path, std::vector<std::uint8_t>(text.begin(), text.end())};
}

// The export options every run shares: TEXCOORD_1 and each page's size, so that a later
// `bake --keep-uv` rasterizes at the packed resolution.
ExportOptions atlasExportOptions(const Atlas& atlas) {
  ExportOptions options;
  options.uvs = &atlas.uvs;
  for (const PageSize& page : atlas.pages) options.pageSizes.emplace_back(page.width, page.height);
  return options;
}

// report.json's run figures: the settings, the wall time since `runStart` (or the phases' sum)
// and every file of `files` (report.json comes after them) relative to `folder`.
RunReport runReport(const fs::path& folder, const std::vector<PendingFile>& files,
                    const PhaseTimes& times, std::chrono::steady_clock::time_point runStart,
                    const RunSettings* settings) {
  RunReport run;
  run.settings = settings;
  if (runStart != std::chrono::steady_clock::time_point{}) {
    run.totalSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - runStart).count();
  } else {
    run.totalSeconds = 0.0;
    for (const auto& phase : times) run.totalSeconds += phase.second;
  }
  for (const PendingFile& file : files)
    run.files.emplace_back(file.path.lexically_relative(folder).generic_string(),
                           file.bytes.size());
  return run;
}

// One light-map format's bytes: "exr" (half float) or "hdr" (Radiance RGBE).
std::vector<std::uint8_t> encodeFloat(const std::string& format, int width, int height,
                                      const std::vector<glm::vec3>& rgb) {
  return format == "exr" ? encodeExrHalf(width, height, rgb)
                         : encodeRadianceHdr(width, height, rgb);
}

void checkBakeMatchesAtlas(const Atlas& atlas, const BakeResult& baked) {
  LB_CHECK(baked.pages.size() == atlas.pages.size())
      << fmt::format("{} baked pages for an atlas of {}", baked.pages.size(), atlas.pages.size());
  for (std::size_t p = 0; p < baked.pages.size(); ++p) {
    const LightmapPage& page = baked.pages[p];
    LB_CHECK(page.width == atlas.pages[p].width && page.height == atlas.pages[p].height)
        << fmt::format("baked page {} is {} x {}, the atlas's {} x {}", p, page.width, page.height,
                       atlas.pages[p].width, atlas.pages[p].height);
  }
}

// What the bake made and which files it becomes: the formats asked for, one PNG encoding (its
// scale from every page's largest value), and ambient occlusion when the bake made it.
LightmapFiles chooseLightmapFiles(const BakeResult& baked, const BakeOutputOptions& options) {
  std::vector<const std::vector<glm::vec3>*> values;
  for (const LightmapPage& page : baked.pages) values.push_back(&page.irradianceOverPi);
  LightmapFiles files;
  files.png = chooseLightmapEncoding(options.pngEncoding, values);
  files.intensity = lightmapIntensity(files.png);
  const auto withAo =
      std::count_if(baked.pages.begin(), baked.pages.end(),
                    [](const LightmapPage& p) { return !p.ambientOcclusion.empty(); });
  LB_CHECK(withAo == 0 || static_cast<std::size_t>(withAo) == baked.pages.size())
      << fmt::format("{} of {} baked pages hold ambient occlusion", withAo, baked.pages.size());
  files.ambientOcclusion = withAo > 0;
  const auto withDirectional =
      std::count_if(baked.pages.begin(), baked.pages.end(),
                    [](const LightmapPage& p) { return !p.directional.empty(); });
  LB_CHECK(withDirectional == 0 || static_cast<std::size_t>(withDirectional) == baked.pages.size())
      << fmt::format("{} of {} baked pages are directional", withDirectional, baked.pages.size());
  files.directional = withDirectional > 0;
  const auto withMask = std::count_if(baked.pages.begin(), baked.pages.end(),
                                      [](const LightmapPage& p) { return !p.shadowMask.empty(); });
  LB_CHECK(withMask == 0 || static_cast<std::size_t>(withMask) == baked.pages.size())
      << fmt::format("{} of {} baked pages have a shadow mask", withMask, baked.pages.size());
  files.shadowMask = withMask > 0;
  if (options.exr) files.formats.emplace_back("exr");
  if (options.hdr) files.formats.emplace_back("hdr");
  return files;
}

// lightmap_<k>.* and ao_<k>.* of every page, in page order; the PNGs for the .glb (and the
// validity masks, once cleanLightmaps has marked every page's texels) go into `exportOptions`.
std::vector<PendingFile> encodePages(const Atlas& atlas, const BakeResult& baked,
                                     const LightmapFiles& files, const fs::path& folder,
                                     ExportOptions& exportOptions) {
  std::vector<PendingFile> out;
  for (std::size_t p = 0; p < baked.pages.size(); ++p) {
    const LightmapPage& page = baked.pages[p];
    exportOptions.pagePngs.push_back(encodeLightmapPng(
        page.width, page.height, page.irradianceOverPi, files.png, static_cast<int>(p)));
    for (const std::string& format : files.formats)
      out.push_back({folder / fmt::format("lightmap_{}.{}", p, format),
                     encodeFloat(format, page.width, page.height, page.irradianceOverPi)});
    if (files.directional) {
      // r as it is in the float formats; (r + 1) / 2 in an RGB PNG, linear, scale 1.
      for (const std::string& format : files.formats)
        out.push_back({folder / fmt::format("directional_{}.{}", p, format),
                       encodeFloat(format, page.width, page.height, page.directional)});
      std::vector<glm::vec3> unit(page.directional.size());
      for (std::size_t i = 0; i < unit.size(); ++i)
        unit[i] = glm::clamp(0.5f * (page.directional[i] + 1.0f), 0.0f, 1.0f);
      LightmapEncoding linear;
      linear.encoding = PngEncoding::Linear;
      linear.scale = 1.0f;
      exportOptions.pageDirectionalPngs.push_back(
          encodeLightmapPng(page.width, page.height, unit, linear, static_cast<int>(p)));
    }
    if (files.shadowMask) {
      std::vector<std::uint8_t> png =
          encodeUnitRgbaPng(page.width, page.height, page.shadowMask, static_cast<int>(p));
      out.push_back({folder / fmt::format("shadowmask_{}.png", p), png});
      exportOptions.pageShadowMaskPngs.push_back(std::move(png));
    }
    if (!files.ambientOcclusion) continue;
    std::vector<glm::vec3> grey(page.ambientOcclusion.size());
    for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = glm::vec3(page.ambientOcclusion[i]);
    for (const std::string& format : files.formats)
      out.push_back({folder / fmt::format("ao_{}.{}", p, format),
                     encodeFloat(format, page.width, page.height, grey)});
    out.push_back(
        {folder / fmt::format("ao_{}.png", p),
         encodeUnitGreyPng(page.width, page.height, page.ambientOcclusion, static_cast<int>(p))});
  }
  if (std::all_of(baked.pages.begin(), baked.pages.end(),
                  [](const LightmapPage& page) { return !page.valid.empty(); }))
    for (std::size_t p = 0; p < baked.pages.size(); ++p) {
      const LightmapPage& page = baked.pages[p];
      // Texels of charts baked for their back (DoubleSided::Auto), for the validity view.
      std::vector<std::uint8_t> fromBack;
      if (p < baked.samples.size() && !baked.chartFromBack.empty()) {
        const std::vector<std::int32_t>& triangle = baked.samples[p].triangle;
        fromBack.assign(triangle.size(), 0);
        for (std::size_t i = 0; i < triangle.size(); ++i) {
          if (triangle[i] < 0) continue;
          const std::int32_t c =
              atlas.charts.chartOfTriangle[static_cast<std::size_t>(triangle[i])];
          fromBack[i] = c >= 0 && static_cast<std::size_t>(c) < baked.chartFromBack.size()
                            ? baked.chartFromBack[static_cast<std::size_t>(c)]
                            : 0;
        }
      }
      exportOptions.pageValidityPngs.push_back(
          encodeValidityPng(page.width, page.height, page.covered, page.valid, fromBack));
    }
  return out;
}

// Every page series a bake owns: a float format not written this time keeps none, so that an
// earlier run's pages in it do not look current.
std::vector<PageSeries> bakePageSeries(const LightmapFiles& files, std::size_t pages) {
  std::vector<PageSeries> series;
  for (const char* format : {"exr", "hdr"}) {
    const bool written =
        std::find(files.formats.begin(), files.formats.end(), format) != files.formats.end();
    series.push_back({"lightmap", format, written ? pages : 0});
    series.push_back({"ao", format, written && files.ambientOcclusion ? pages : 0});
    series.push_back({"directional", format, written && files.directional ? pages : 0});
  }
  series.push_back({"ao", "png", files.ambientOcclusion ? pages : 0});
  series.push_back({"shadowmask", "png", files.shadowMask ? pages : 0});
  return series;
}

// Files `prefix_<k>.<ext>` from k = series.pages on, as far as they run without a gap.
void removeStalePages(const fs::path& folder, const PageSeries& series) {
  std::error_code ec;
  auto path = [&](std::size_t k) {
    return folder / fmt::format("{}_{}.{}", series.prefix, k, series.extension);
  };
  for (std::size_t k = series.pages; fs::exists(path(k)); ++k) fs::remove(path(k), ec);
}

}  // namespace

OutputFiles encodeUnwrapOutputs(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                                const OutputOptions& options, PhaseTimes times) {
  const EncodeClock clock;
  OutputFiles out;
  out.folder = options.folder;
  out.scene = scenePathIn(options.folder, options.sceneName, scene);
  out.files = encodeGltf(scene, out.scene, atlasExportOptions(atlas));
  for (std::size_t p = 0; p < atlas.pages.size(); ++p)
    out.files.push_back({options.folder / fmt::format("charts_{}.png", p),
                         chartDebugPng(scene, atlas, static_cast<int>(p))});
  times.emplace_back("write", clock.seconds());
  const RunReport run =
      runReport(options.folder, out.files, times, options.runStart, options.settings);
  out.files.push_back(
      textFile(options.folder / "report.json", unwrapReportJson(scene, atlas, stats, times, run)));
  out.pageSeries.push_back({"charts", "png", atlas.pages.size()});
  return out;
}

OutputFiles encodeBakeOutputs(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                              const BakeResult& baked, const PostStats* post,
                              const BakeOutputOptions& options, PhaseTimes times) {
  const EncodeClock clock;
  checkBakeMatchesAtlas(atlas, baked);
  OutputFiles out;
  out.folder = options.folder;
  out.scene = scenePathIn(options.folder, options.sceneName, scene);
  out.lightmaps = chooseLightmapFiles(baked, options);
  ExportOptions exportOptions = atlasExportOptions(atlas);
  exportOptions.lightmapEncoding = out.lightmaps.png;
  exportOptions.lightmapIntensity = out.lightmaps.intensity;
  if (options.probes) exportOptions.probesUri = "probes.json";
  for (std::size_t c = 0; c < baked.shadowMaskLights.size(); ++c) {
    const Light& light = scene.lights[static_cast<std::size_t>(baked.shadowMaskLights[c])];
    exportOptions.shadowMaskLights.push_back(
        {light.sourceNode, light.sourceLight, static_cast<int>(c)});
  }
  std::vector<PendingFile> pages =
      encodePages(atlas, baked, out.lightmaps, options.folder, exportOptions);
  // The scene first: writeFilesAtomic renames it last, once its light maps are in place.
  out.files = encodeGltf(scene, out.scene, exportOptions);
  out.files.insert(out.files.end(), std::make_move_iterator(pages.begin()),
                   std::make_move_iterator(pages.end()));
  if (options.probes)
    out.files.push_back(textFile(options.folder / "probes.json", probesJson(*options.probes)));
  times.emplace_back("write", clock.seconds());
  RunReport run = runReport(options.folder, out.files, times, options.runStart, options.settings);
  run.probes = options.probes;
  out.files.push_back(
      textFile(options.folder / "report.json",
               bakeReportJson(scene, atlas, stats, baked, times, &out.lightmaps, post, run)));
  out.pageSeries = bakePageSeries(out.lightmaps, baked.pages.size());
  return out;
}

void writeOutputs(const Scene& scene, const OutputFiles& outputs,
                  const std::function<void()>& beforeEachWrite) {
  std::vector<fs::path> paths;
  for (const PendingFile& file : outputs.files) paths.push_back(file.path);
  checkNotOverwritingInputs(scene, paths);
  const fs::path& dir = outputs.folder;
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
    throw Error(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  }
  try {
    writeFilesAtomic(outputs.files, beforeEachWrite);
  } catch (...) {
    removeCreated();
    throw;
  }
  // Only once this run's files are in place, so that a failed run changes nothing.
  for (const PageSeries& series : outputs.pageSeries) removeStalePages(dir, series);
}

namespace {

std::uint64_t atlasTexels(const Atlas& atlas) {
  std::uint64_t texels = 0;
  for (const PageSize& page : atlas.pages)
    texels += static_cast<std::uint64_t>(page.width) * static_cast<std::uint64_t>(page.height);
  return texels;
}

}  // namespace

std::uint64_t estimateBakeOutputBytes(const Atlas& atlas, const BakeOutputOptions& options,
                                      bool ambientOcclusion) {
  constexpr std::uint64_t kExr = 6, kHdr = 4, kPng = 4, kMask = 1, kGreyPng = 1;  // per texel
  const std::uint64_t floats = (options.exr ? kExr : 0) + (options.hdr ? kHdr : 0);
  const std::uint64_t perTexel = floats + kPng + kMask + (ambientOcclusion ? floats + kGreyPng : 0);
  return atlasTexels(atlas) * perTexel;
}

std::uint64_t estimateUnwrapOutputBytes(const Atlas& atlas) {
  constexpr std::uint64_t kRgbaPng = 4;  // per texel
  return atlasTexels(atlas) * kRgbaPng;
}

void checkOutputFolder(const Scene& scene, const fs::path& folder, const std::string& sceneName) {
  checkNotOverwritingInputs(scene, {scenePathIn(folder, sceneName, scene), folder / "report.json"});
}

}  // namespace lightbake

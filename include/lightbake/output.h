// Output: what a run writes, encoded from the stages' results, and written as one set.
//
// Contract:
// - encode* functions only encode: they read the stage results they are given, write nothing and
//   return every file of the run as bytes (OutputFiles), so that writeOutputs can put them in
//   place together. The bytes depend only on the arguments (not on the clock, nor on the thread
//   count); report.json's figures under "seconds" are the PhaseTimes given, plus the encoding's
//   own time as "write".
// - The results handed in must belong together: `atlas` packed for `scene`, `baked` baked on
//   `atlas` (one LightmapPage per atlas page), `stats` measured on `atlas`. Results that do not
//   match are a caller's bug: CheckFailure (error.h).
// - writeOutputs throws Error (naming the file and the problem) when a file cannot be written or
//   would replace one of the scene's inputs; then no file of the set has changed and a folder it
//   created is removed again.
//
// The file names, in the output folder (k counts pages from 0):
//   <scene>.glb          the scene with TEXCOORD_1 (and, baked, MOZ_lightmap PNGs: io.h)
//   lightmap_<k>.exr     E/pi, linear half float; lightmap_<k>.hdr: the same as Radiance RGBE
//   ao_<k>.exr|hdr|png   ambient occlusion when the bake made it (BakeOptions::aoDistance > 0)
//   directional_<k>.exr|hdr  LightmapPage::directional r as it is (BakeOptions::directional);
//                        in the .glb as an RGB PNG, c = round(255 (r + 1) / 2)
//   shadowmask_<k>.png   LightmapPage::shadowMask (BakeOptions::shadowmask with a mixed light):
//                        RGBA8, linear, c = round(255 v), also in the .glb
//   charts_<k>.png       an unwrap's chart debug images
//   probes.json          light probes (BakeOutputOptions::probes, probes.h)
//   report.json          the run's figures (unwrapReportJson, bakeReportJson)
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <lightbake/bake.h>
#include <lightbake/files.h>
#include <lightbake/lightmap_encoding.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/probes.h>
#include <lightbake/scene.h>
#include <lightbake/unwrap.h>

namespace lightbake {

// Seconds spent per phase, in the order they ran.
using PhaseTimes = std::vector<std::pair<std::string, double>>;

// The light-map files a bake wrote, so that report.json says how to read them back.
struct LightmapFiles {
  std::vector<std::string> formats;  // of lightmap_<k>.* (and ao_<k>.*): "exr", "hdr"
  LightmapEncoding png;              // the PNGs in the .glb
  float intensity = 1.0f;            // their MOZ_lightmap intensity
  bool ambientOcclusion = false;     // ao_<k>.* and ao_<k>.png were written
  bool directional = false;          // directional_<k>.* and their PNGs in the .glb were written
  bool shadowMask = false;           // shadowmask_<k>.png, also in the .glb, were written
};

// What a run was asked for, as report.json's "settings" says it back: the options of every
// stage that shaped the files, and how the sky was given.
struct RunSettings {
  UnwrapOptions unwrap;
  PackOptions pack;
  bool keepUv = false;       // the scene's own TEXCOORD_1 baked (atlasFromLightmapUVs)
  bool autoDensity = false;  // unwrap.texelsPerUnit is defaultTexelsPerUnit's (pack.h)
  bool contactCuts = false;  // cutAtContacts ran before the unwrap; what it did:
  ContactCuts cuts;
  BakeOptions bake;     // its skyMap is not read: `skyFile` names the sky image
  std::string skyFile;  // the sky image's path; empty: bake.skyRadiance
  PostOptions post;
};

// Where a run's files go and what the scene file is called.
struct OutputOptions {
  std::filesystem::path folder;  // created by writeOutputs when missing
  std::string sceneName;         // <sceneName>.glb; empty: the stem of Scene::sourcePath
  // When the run began: report.json's seconds.total is the wall time from here until the report
  // is made (the files' writing after it is not in). Left at its default: the sum of the phases.
  std::chrono::steady_clock::time_point runStart{};
  const RunSettings* settings = nullptr;  // report.json's "settings"; none when null
};

struct BakeOutputOptions {
  std::filesystem::path folder;
  std::string sceneName;
  PngEncoding pngEncoding = PngEncoding::Rgbm;       // of the light maps inside the .glb (README)
  bool exr = true;                                   // lightmap_<k>.exr (and ao_<k>.exr)
  bool hdr = false;                                  // lightmap_<k>.hdr (and ao_<k>.hdr)
  std::chrono::steady_clock::time_point runStart{};  // as OutputOptions::runStart
  const RunSettings* settings = nullptr;             // as OutputOptions::settings
  // Light probes (`bake --probes`): probes.json (probesJson), named in the .glb's scenes as
  // extras.lightbake.probes and in report.json as "probes"; null: none.
  const ProbeSet* probes = nullptr;
};

// Files prefix_<k>.extension of which a run writes `pages` (k < pages). An earlier run's files
// of the series from k = pages on would pass for this run's, so writeOutputs removes them.
struct PageSeries {
  std::string prefix, extension;
  std::size_t pages = 0;
};

struct OutputFiles {
  std::filesystem::path folder;
  std::filesystem::path scene;     // the scene file among `files`
  std::vector<PendingFile> files;  // the scene first (renamed into place last), report.json last
  std::vector<PageSeries> pageSeries;
  LightmapFiles lightmaps;  // a bake's: the formats and the PNG encoding it chose
};

// An unwrap's files: the scene with TEXCOORD_1 and each page's size (no light maps), one
// charts_<k>.png per page, report.json. `times` are the phases so far.
OutputFiles encodeUnwrapOutputs(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                                const OutputOptions& options, PhaseTimes times);

// A bake's files: the scene with TEXCOORD_1 and MOZ_lightmap (one PNG per page in
// options.pngEncoding, one scale for every page; validity masks when cleanLightmaps marked the
// texels), lightmap_<k> in the float formats asked for, ao_<k> in those and as PNG when the bake
// made ambient occlusion, report.json with the post figures when `post` is given.
OutputFiles encodeBakeOutputs(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                              const BakeResult& baked, const PostStats* post,
                              const BakeOutputOptions& options, PhaseTimes times);

// Writes `outputs` as one set (writeFilesAtomic) into their folder, creating it, then removes the
// page files of an earlier run that this run's page series leave over. Refuses, before creating
// anything, a file that is one of the scene's inputs. `beforeEachWrite` is writeFilesAtomic's
// (files.h): an exception it throws (a caller's cancel) leaves every file as it was and removes
// the folders this call created.
void writeOutputs(const Scene& scene, const OutputFiles& outputs,
                  const std::function<void()>& beforeEachWrite = {});

// Rough sizes of a run's files, for checkFolderWritable (files.h) before the work starts: every
// page's texels times the bytes a texel takes uncompressed in each file made of it (a bake: RGB
// half-float EXR 6, RGBE HDR 4, the .glb's PNG 4 and its validity mask 1, and ambient occlusion
// in the same formats plus a grey PNG when `ambientOcclusion`; an unwrap: its RGBA chart PNGs).
// The files compress, so this is an upper bound for the pages; the scene's own bytes are not in.
std::uint64_t estimateBakeOutputBytes(const Atlas& atlas, const BakeOutputOptions& options,
                                      bool ambientOcclusion);
std::uint64_t estimateUnwrapOutputBytes(const Atlas& atlas);

// Throws Error when the scene file or report.json of a run into `folder` would replace one of
// the scene's inputs: for refusing such a run before an unwrap or a bake is spent on it
// (writeOutputs checks every file again).
void checkOutputFolder(const Scene& scene, const std::filesystem::path& folder,
                       const std::string& sceneName = {});

// What report.json says of the run as a whole: "lightbakeVersion" always; "settings" when
// `settings` is given; "seconds.total" when totalSeconds is not negative; "files" (each file
// written, its path relative to the output folder and its bytes; report.json itself without
// bytes) when `files` is not empty.
struct RunReport {
  const RunSettings* settings = nullptr;
  double totalSeconds = -1.0;
  std::vector<std::pair<std::string, std::uint64_t>> files;
  const ProbeSet* probes = nullptr;  // "probes": count, invalid, spacing, samples, rays, seconds
};

// report.json for an unwrap: charts, pages (width, height), utilization, density mean and
// coefficient of variation, stretch, seam length ratio, warnings, time per phase.
std::string unwrapReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                             const PhaseTimes& times, const RunReport& run = {});

// report.json for a bake: the unwrap's figures plus texels, rays by kind, rays per second; with
// `files` a "lightmaps" section (formats, the PNG encoding, its parameters and formula); with
// `post` the clean-up's figures as "post": invalid, refilled and dilated texels, seam edges and
// steps before and after stitching.
std::string bakeReportJson(const Scene& scene, const Atlas& atlas, const AtlasStats& stats,
                           const BakeResult& baked, const PhaseTimes& times,
                           const LightmapFiles* files = nullptr, const PostStats* post = nullptr,
                           const RunReport& run = {});

// A PNG of one page: each chart in its own colour over a checker of texel size; texels no
// chart covers stay dark.
std::vector<std::uint8_t> chartDebugPng(const Scene& scene, const Atlas& atlas, int page);

// A summary of the scene for `lightbake inspect`: counts, bounds, materials, lights, warnings.
std::string describeScene(const Scene& scene);
std::string describeSceneJson(const Scene& scene);

}  // namespace lightbake

// The output stage: which files a bake and an unwrap make, in what order, how they are written as
// a set (stale pages of an earlier run removed, inputs never replaced), and that results which do
// not belong together are refused as a caller's bug.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <lightbake/bake.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/files.h>
#include <lightbake/io.h>
#include <lightbake/output.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/unwrap.h>
#include <lightbake/version.h>

#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;

class Output : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(std::string("output_") +
                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
    makeQuadScene().write(dir_ / "in.glb");
    scene_ = loadScene(dir_ / "in.glb");
    UnwrapOptions unwrapOptions;
    unwrapOptions.texelsPerUnit = 8.0f;
    atlas_ = unwrapAndPack(scene_, unwrapOptions, PackOptions{});
    stats_ = measureAtlas(scene_, atlas_, PackOptions{}.padding);
  }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }

  // One sample of a constant sky, with ambient occlusion when `aoMetres` > 0, cleaned up.
  BakeResult baked(float aoMetres) {
    BakeOptions options;
    options.samples = 1;
    options.skyRadiance = glm::vec3(1.0f);
    options.aoDistance = aoMetres;
    BakeResult result = bake(scene_, atlas_, options);
    post_ = cleanLightmaps(scene_, atlas_, result);
    return result;
  }

  static std::vector<std::string> names(const OutputFiles& out) {
    std::vector<std::string> found;
    for (const PendingFile& f : out.files) found.push_back(f.path.filename().string());
    return found;
  }

  fs::path dir_;
  Scene scene_;
  Atlas atlas_;
  AtlasStats stats_;
  PostStats post_;
};

TEST_F(Output, BakeFilesAreTheSceneFirstAndTheReportLast) {
  const BakeResult result = baked(0.5f);
  BakeOutputOptions options;
  options.folder = dir_ / "out";
  options.hdr = true;
  const OutputFiles out =
      encodeBakeOutputs(scene_, atlas_, stats_, result, &post_, options, {{"bake", 1.5}});
  ASSERT_EQ(atlas_.pages.size(), 1u);
  EXPECT_EQ(names(out),
            (std::vector<std::string>{"in.glb", "lightmap_0.exr", "lightmap_0.hdr", "ao_0.exr",
                                      "ao_0.hdr", "ao_0.png", "report.json"}));
  EXPECT_EQ(out.scene, dir_ / "out" / "in.glb");
  EXPECT_EQ(out.lightmaps.formats, (std::vector<std::string>{"exr", "hdr"}));
  EXPECT_TRUE(out.lightmaps.ambientOcclusion);
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "encoding writes nothing";

  const nlohmann::json report = nlohmann::json::parse(
      std::string(out.files.back().bytes.begin(), out.files.back().bytes.end()));
  ASSERT_TRUE(report["seconds"].is_object());
  EXPECT_EQ(report["seconds"]["bake"].get<double>(), 1.5) << "the phases given";
  EXPECT_TRUE(report["seconds"].contains("write")) << "and the encoding's own";
  EXPECT_EQ(report["lightmaps"]["formats"], nlohmann::json({"exr", "hdr"}));
  EXPECT_TRUE(report.contains("post"));
}

// report.json says the version, the settings it was given, the run's total time and exactly the
// files written: each listed path exists with the bytes listed, and the folder holds no other.
TEST_F(Output, TheReportListsTheVersionSettingsTotalTimeAndEveryFileWritten) {
  const BakeResult result = baked(0.0f);
  RunSettings settings;
  settings.unwrap.texelsPerUnit = 8.0f;
  settings.pack.padding = 3;
  settings.bake.bounces = 2;
  settings.bake.seed = 77;
  settings.bake.samples = 9;
  settings.bake.supersample = 3;
  settings.bake.skyRadiance = glm::vec3(0.5f, 0.25f, 1.0f);
  settings.post.denoise = false;
  BakeOutputOptions options;
  options.folder = dir_ / "out";
  options.hdr = true;
  options.pngEncoding = PngEncoding::Rgbm;
  options.settings = &settings;
  options.runStart = std::chrono::steady_clock::now() - std::chrono::seconds(30);
  const OutputFiles out =
      encodeBakeOutputs(scene_, atlas_, stats_, result, &post_, options, {{"bake", 1.5}});
  writeOutputs(scene_, out);
  const nlohmann::json report = nlohmann::json::parse(readBytes(dir_ / "out" / "report.json"));

  EXPECT_EQ(report["lightbakeVersion"], kVersion);
  const double total = report["seconds"]["total"].get<double>();
  EXPECT_GE(total, 30.0);
  EXPECT_LT(total, 300.0);
  const nlohmann::json& s = report["settings"];
  EXPECT_EQ(s["bake"]["bounces"], 2);
  EXPECT_EQ(s["bake"]["seed"], 77);
  EXPECT_EQ(s["bake"]["samples"], 9);
  EXPECT_EQ(s["bake"]["supersample"], 3);
  EXPECT_EQ(s["bake"]["sky"]["radiance"], nlohmann::json({0.5, 0.25, 1.0}));
  EXPECT_EQ(s["pack"]["padding"], 3);
  EXPECT_EQ(s["pack"]["maxSize"], PackOptions{}.maxSize);
  EXPECT_EQ(s["pack"]["pow2"], true);
  EXPECT_EQ(s["unwrap"]["texelsPerUnit"], 8.0);
  EXPECT_EQ(s["post"]["denoise"], false);
  EXPECT_EQ(s["pngEncoding"], "rgbm");

  std::set<std::string> listed;
  for (const nlohmann::json& f : report["files"]) {
    const std::string path = f["path"].get<std::string>();
    listed.insert(path);
    ASSERT_TRUE(fs::exists(dir_ / "out" / path)) << path;
    if (path != "report.json") {
      EXPECT_EQ(f["bytes"].get<std::uintmax_t>(), fs::file_size(dir_ / "out" / path)) << path;
    }
  }
  std::set<std::string> written;
  for (const auto& entry : fs::directory_iterator(dir_ / "out"))
    written.insert(entry.path().filename().string());
  EXPECT_EQ(listed, written);
  EXPECT_EQ(listed,
            (std::set<std::string>{"in.glb", "lightmap_0.exr", "lightmap_0.hdr", "report.json"}));
}

// The default PNG encoding on a normally lit surface: a 4 m floor under a 10 cd point light
// 0.7 m above its centre (E/pi from 2.0 below the light to 0.028 in the corners, a range of 72),
// baked direct (exact). Decoded back, the light map is within 0.5% of the float map (relative, RGB)
// at the 95th percentile over lit texels; rgbm's steps are 1/128 of the texel's largest channel at
// most, so rounding errs 0.4% at most where the texel is brighter than 1/255 of the hottest. The
// old default, linear with its scale at the hottest texel, puts the corners at codes of 3 or 4 and
// errs well past the bound.
TEST_F(Output, TheDefaultPngEncodingDecodesCloseToTheFloatMap) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)}, "floor")}});
  addLight(b, {{"type", "point"}, {"intensity", 10.0}}, {{"translation", {0.0, 0.7, 0.0}}});
  b.write(dir_ / "floor.glb");
  const Scene scene = loadScene(dir_ / "floor.glb");
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 16.0f;
  const Atlas atlas = unwrapAndPack(scene, unwrapOptions, PackOptions{});
  BakeOptions direct;
  direct.bounces = 0;
  direct.samples = 1;
  BakeResult result = bake(scene, atlas, direct);
  cleanLightmaps(scene, atlas, result);
  ASSERT_EQ(result.pages.size(), 1u);
  const LightmapPage& page = result.pages[0];

  auto p95 = [&](PngEncoding kind) {
    const LightmapEncoding e = chooseLightmapEncoding(kind, {&page.irradianceOverPi});
    const std::vector<std::uint8_t> bytes =
        quantizeLightmap(page.width, page.height, page.irradianceOverPi, e, 0);
    const std::size_t channels = static_cast<std::size_t>(lightmapChannels(e));
    std::vector<double> errors;
    for (std::size_t i = 0; i < page.valid.size(); ++i) {
      const glm::dvec3 f(page.irradianceOverPi[i]);
      if (!page.valid[i] || !(glm::length(f) > 0)) continue;
      std::array<std::uint8_t, 4> rgba{0, 0, 0, 255};
      for (std::size_t c = 0; c < channels && c < rgba.size(); ++c)
        rgba[c] = bytes[i * channels + c];
      errors.push_back(glm::length(glm::dvec3(decodeLightmapTexel(e, rgba)) - f) / glm::length(f));
    }
    EXPECT_GT(errors.size(), 2000u) << "lit texels";
    std::sort(errors.begin(), errors.end());
    return errors[errors.size() * 95 / 100];
  };
  const float hottest = lightmapScale({&page.irradianceOverPi});
  EXPECT_NEAR(hottest, 10.0 / 0.49 / kPi, 0.05 * 10.0 / 0.49 / kPi) << "E/pi below the light";
  EXPECT_LE(p95(BakeOutputOptions{}.pngEncoding), 0.005);
  EXPECT_GT(p95(PngEncoding::Linear), 0.02) << "the old default fails the bound";
}

TEST_F(Output, WriteRemovesPagesAnEarlierRunLeft) {
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  for (const char* name : {"lightmap_0.exr", "lightmap_1.exr", "lightmap_1.hdr", "lightmap_2.hdr",
                           "ao_0.png", "charts_3.png"})
    writeText(out / name, "old");
  BakeOutputOptions options;
  options.folder = out;
  options.exr = false;
  options.hdr = true;
  writeOutputs(scene_, encodeBakeOutputs(scene_, atlas_, stats_, baked(0.0f), &post_, options, {}));
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(out)) left.push_back(entry.path().filename());
  std::sort(left.begin(), left.end());
  // .exr is not written this time, pages past the first are not this run's, nor is AO; charts_*
  // belong to an unwrap.
  EXPECT_EQ(left,
            (std::vector<std::string>{"charts_3.png", "in.glb", "lightmap_0.hdr", "report.json"}));
}

TEST_F(Output, UnwrapFilesAreTheSceneChartsAndReport) {
  OutputOptions options;
  options.folder = dir_ / "unwrap";
  options.sceneName = "named";
  const OutputFiles out = encodeUnwrapOutputs(scene_, atlas_, stats_, options, {});
  EXPECT_EQ(names(out), (std::vector<std::string>{"named.glb", "charts_0.png", "report.json"}));
  ASSERT_EQ(out.pageSeries.size(), 1u);
  EXPECT_EQ(out.pageSeries[0].prefix, "charts");
  EXPECT_EQ(out.pageSeries[0].pages, 1u);
  writeOutputs(scene_, out);
  EXPECT_TRUE(fs::exists(dir_ / "unwrap" / "named.glb"));
}

TEST_F(Output, InputsAreNeverReplaced) {
  EXPECT_THROW(checkOutputFolder(scene_, dir_), Error) << "in.glb is the input";
  EXPECT_NO_THROW(checkOutputFolder(scene_, dir_ / "elsewhere"));
  const std::vector<std::uint8_t> before = readBytes(dir_ / "in.glb");
  OutputOptions options;
  options.folder = dir_;
  EXPECT_THROW(writeOutputs(scene_, encodeUnwrapOutputs(scene_, atlas_, stats_, options, {})),
               Error);
  EXPECT_EQ(readBytes(dir_ / "in.glb"), before);
  EXPECT_FALSE(fs::exists(dir_ / "report.json"));
}

// What a cancel (the CLI's SIGINT) throws from the write hook.
struct Cancelled {};

// The folder holds exactly these names.
std::vector<std::string> listing(const fs::path& folder) {
  std::vector<std::string> found;
  for (const auto& entry : fs::directory_iterator(folder)) found.push_back(entry.path().filename());
  std::sort(found.begin(), found.end());
  return found;
}

TEST_F(Output, ACancelDuringTheWriteLeavesTheEarlierSetAndNoTemporary) {
  BakeOutputOptions options;
  options.folder = dir_ / "out";
  const OutputFiles out =
      encodeBakeOutputs(scene_, atlas_, stats_, baked(0.0f), &post_, options, {});
  writeOutputs(scene_, out);
  const std::vector<std::string> before = listing(dir_ / "out");
  const std::vector<std::uint8_t> sceneBefore = readBytes(out.scene);
  writeText(dir_ / "out" / "in.glb", "earlier");
  // Cancelled before each of the files and before the renames: nothing changes at any of them.
  for (std::size_t cancelAt = 0; cancelAt <= out.files.size(); ++cancelAt) {
    std::size_t calls = 0;
    EXPECT_THROW(writeOutputs(scene_, out,
                              [&] {
                                if (calls++ == cancelAt) throw Cancelled{};
                              }),
                 Cancelled);
    EXPECT_EQ(listing(dir_ / "out"), before) << "cancelled at call " << cancelAt;
    EXPECT_EQ(readBytes(out.scene), std::vector<std::uint8_t>({'e', 'a', 'r', 'l', 'i', 'e', 'r'}));
  }
  std::size_t calls = 0;
  writeOutputs(scene_, out, [&] { ++calls; });
  EXPECT_EQ(calls, out.files.size() + 1) << "once a file and once before the renames";
  EXPECT_EQ(readBytes(out.scene), sceneBefore);
}

TEST_F(Output, ACancelDuringTheWriteRemovesTheFolderItCreated) {
  OutputOptions options;
  options.folder = dir_ / "new" / "deeper";
  const OutputFiles out = encodeUnwrapOutputs(scene_, atlas_, stats_, options, {});
  std::size_t calls = 0;
  EXPECT_THROW(writeOutputs(scene_, out,
                            [&] {
                              if (++calls == 2) throw Cancelled{};
                            }),
               Cancelled);
  EXPECT_FALSE(fs::exists(dir_ / "new"));
}

// A PID no process holds: a child's, once it has exited and been reaped.
long deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

TEST_F(Output, StaleTemporariesOfDeadRunsAreRemoved) {
  const fs::path folder = dir_ / "stale";
  fs::create_directories(folder);
  const long dead = deadPid();
  const std::string live = std::to_string(static_cast<long>(::getpid()));
  const std::string d = std::to_string(dead);
  const std::vector<std::string> names{
      "x.glb.tmp" + d, "lightmap_0.exr.tmp" + live, ".tmp" + d, "x.tmp", "x.tmp0" + d, "x.tmp12a",
      "x.old" + d};
  for (const std::string& name : names) writeText(folder / name, "partial");
  fs::create_directories(folder / ("sub.tmp" + std::to_string(dead)));
  const std::vector<fs::path> removed = removeStaleTemporaries(folder);
  EXPECT_EQ(removed, std::vector<fs::path>{folder / ("x.glb.tmp" + std::to_string(dead))});
  EXPECT_EQ(listing(folder).size(), 7u) << "a running process's, look-alikes and folders stay";
  EXPECT_TRUE(removeStaleTemporaries(dir_ / "missing").empty());
}

TEST_F(Output, AnUnwritableFolderIsRefusedNamingIt) {
  writeText(dir_ / "plain", "a file");
  try {
    checkFolderWritable(dir_ / "plain" / "out");
    ADD_FAILURE() << "a folder under a regular file was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("plain/out: cannot write there"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(checkFolderWritable(dir_ / "to" / "be" / "made"));
  EXPECT_FALSE(fs::exists(dir_ / "to")) << "the check creates nothing";
  EXPECT_EQ(listing(dir_), (std::vector<std::string>{"in.glb", "plain"})) << "nor leaves a probe";
  try {
    checkFolderWritable(dir_, std::uint64_t{1} << 62);  // more than any disk
    ADD_FAILURE() << "4.6 EB fitted";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(" MB free, the output needs about 4611686018427.4 MB"),
              std::string::npos)
        << message;
  }
}

TEST_F(Output, TheOutputEstimateCountsEveryPageTexelOfEachFormat) {
  BakeOutputOptions exrOnly, both;
  both.hdr = true;
  std::uint64_t texels = 0;
  for (const PageSize& page : atlas_.pages)
    texels += static_cast<std::uint64_t>(page.width) * page.height;
  ASSERT_GT(texels, 0u);
  // EXR 6, the .glb's PNG 4 and mask 1; HDR 4 more; AO the float formats again and a grey PNG.
  EXPECT_EQ(estimateBakeOutputBytes(atlas_, exrOnly, false), texels * 11);
  EXPECT_EQ(estimateBakeOutputBytes(atlas_, both, false), texels * 15);
  EXPECT_EQ(estimateBakeOutputBytes(atlas_, both, true), texels * 26);
  EXPECT_EQ(estimateUnwrapOutputBytes(atlas_), texels * 4);
}

TEST_F(Output, ABakeOfAnotherAtlasIsACheckFailure) {
  BakeResult result = baked(0.0f);
  result.pages.push_back(result.pages.front());
  EXPECT_THROW(encodeBakeOutputs(scene_, atlas_, stats_, result, &post_, {}, {}), CheckFailure);
}

}  // namespace
}  // namespace lightbake::test

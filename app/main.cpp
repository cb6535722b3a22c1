// The `lightbake` command: a thin shell over the library. Exit codes: 0 success, 1 bad input,
// 2 bad usage.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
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

struct UnwrapArgs {
  std::string input, outputDir;
  lightbake::UnwrapOptions unwrap;
  lightbake::PackOptions pack;
};

void addUnwrapOptions(CLI::App* cmd, UnwrapArgs& a) {
  static const std::map<std::string, lightbake::UnwrapMode> modes{
      {"charts", lightbake::UnwrapMode::Charts}, {"axis", lightbake::UnwrapMode::Axis}};
  cmd->add_option("--unwrap", a.unwrap.mode,
                  "charts: planar groups on their own plane + LSCM (default); axis: world-axis "
                  "planar projection")
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case));
  cmd->add_option("--texels-per-unit", a.unwrap.texelsPerUnit, "texels per metre")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--max-size", a.pack.maxSize, "largest page side in texels")
      ->check(CLI::Range(8, 16384))
      ->capture_default_str();
  cmd->add_flag("--pow2,!--no-pow2", a.pack.pow2, "page sides are powers of two (default on)");
  cmd->add_option("--padding", a.pack.padding, "empty texels between charts")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--max-pages", a.pack.maxPages, "more pages than this is an error")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

int runUnwrap(const UnwrapArgs& a) {
  Stopwatch clock;
  lightbake::PhaseTimes times;
  const lightbake::Scene scene = lightbake::loadScene(a.input);
  times.emplace_back("import", clock.lap());
  printWarnings(scene);
  lightbake::Charts charts = lightbake::unwrap(scene, a.unwrap);
  times.emplace_back("unwrap", clock.lap());
  const lightbake::Atlas atlas = lightbake::pack(scene, std::move(charts), a.pack);
  times.emplace_back("pack", clock.lap());
  for (const std::string& w : atlas.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", scene.sourcePath.c_str(), w.c_str());
  const lightbake::AtlasStats stats = lightbake::measureAtlas(scene, atlas, a.pack.padding);
  times.emplace_back("measure", clock.lap());

  const fs::path dir(a.outputDir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw lightbake::Error(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  const fs::path scenePath = dir / (fs::path(a.input).stem().string() + ".glb");
  lightbake::ExportOptions exportOptions;
  exportOptions.uvs = &atlas.uvs;
  lightbake::writeGltf(scene, scenePath, exportOptions);
  for (std::size_t p = 0; p < atlas.pages.size(); ++p)
    lightbake::writeFileAtomic(dir / fmt::format("charts_{}.png", p),
                               lightbake::chartDebugPng(scene, atlas, static_cast<int>(p)));
  // Pages an earlier run wrote beyond this run's count would be mistaken for this run's.
  for (std::size_t p = atlas.pages.size(); fs::exists(dir / fmt::format("charts_{}.png", p)); ++p)
    fs::remove(dir / fmt::format("charts_{}.png", p), ec);
  times.emplace_back("write", clock.lap());
  lightbake::writeFileAtomic(dir / "report.json",
                             lightbake::unwrapReportJson(scene, atlas, stats, times));
  std::fprintf(stderr,
               "%zu charts on %zu pages, utilization %.1f%%, density CV %.4f, stretch %.4f; wrote "
               "%s, charts_*.png, report.json\n",
               stats.charts, stats.pages, 100.0 * stats.utilization, stats.densityCV,
               stats.stretchMean, scenePath.string().c_str());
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
      return runUnwrap(unwrapArgs);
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

// The `lightbake` command: a thin shell over the library. Exit codes: 0 success, 1 bad input,
// 2 bad usage.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <lightbake/lightbake.h>

namespace fs = std::filesystem;

namespace {

constexpr int kBadInput = 1;
constexpr int kBadUsage = 2;

void printWarnings(const lightbake::Scene& scene) {
  for (const std::string& w : scene.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", scene.sourcePath.c_str(), w.c_str());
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

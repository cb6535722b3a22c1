#include "fuzz_util.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include <signal.h>
#include <unistd.h>

#include <lightbake/io.h>

#include "core/image.h"
#include "core/memory_budget.h"
#include "image_writers.h"
#include "io/import_internal.h"
#include "test_scenes.h"

namespace lightbake::fuzz {
namespace fs = std::filesystem;

namespace {

void writeBytes(const fs::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) throw std::runtime_error("fuzz: cannot write " + path.string());
}

// A run that crashed never reached its atexit: remove the folders of processes that are gone.
void removeStaleWorkDirs(const fs::path& base) {
  std::error_code ec;
  const std::string prefix = "lightbake-fuzz-";
  for (const auto& entry : fs::directory_iterator(base, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
      fs::remove_all(entry.path(), ec);
  }
}

void removeWorkDir() {
  std::error_code ec;
  fs::remove_all(workDir(), ec);
}

}  // namespace

std::vector<std::uint8_t> fixedBuffer() {
  return test::makeQuadScene().bin;
}

std::vector<std::uint8_t> fixedPng() {
  return test::makePng(2, 2, {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 128});
}

std::vector<std::uint8_t> fixedJpeg() {
  std::vector<std::uint8_t> rgb(8 * 8 * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i * 7);
  return encodeJpeg(8, 8, 3, rgb.data(), 90);
}

const fs::path& workDir() {
  static const fs::path dir = [] {
    std::error_code ec;
    const fs::path base =
        fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
    removeStaleWorkDirs(base);
    fs::path d = base / ("lightbake-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(d, ec);
    fs::create_directories(d);
    const std::vector<std::uint8_t> buffer = fixedBuffer(), png = fixedPng(), jpeg = fixedJpeg();
    writeBytes(d / kBufferFile, buffer.data(), buffer.size());
    writeBytes(d / kPngFile, png.data(), png.size());
    writeBytes(d / kJpegFile, jpeg.data(), jpeg.size());
    return d;
  }();
  static const bool registered = std::atexit(removeWorkDir) == 0;
  (void)registered;
  return dir;
}

fs::path writeInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const fs::path path = workDir() / name;
  writeBytes(path, data, size);
  return path;
}

std::uint64_t memoryLimit() {
  static const std::uint64_t limit = [] {
    const char* mb = std::getenv("LIGHTBAKE_FUZZ_MEMORY_MB");
    const long long value = mb ? std::atoll(mb) : 0;
    return std::uint64_t(value > 0 ? value : 32) << 20;
  }();
  return limit;
}

LoadOptions loadOptions() {
  LoadOptions options;
  options.memoryLimit = memoryLimit();
  return options;
}

Warnings loadGltfInput(const std::uint8_t* data, std::size_t size) {
  return loadScene(writeInput("scene.gltf", data, size), loadOptions()).warnings;
}

Warnings loadGlbInput(const std::uint8_t* data, std::size_t size) {
  return loadScene(writeInput("scene.glb", data, size), loadOptions()).warnings;
}

Warnings loadObjInput(const std::uint8_t* data, std::size_t size) {
  const std::uint8_t* end = data + size;
  const std::uint8_t* cut = std::search(data, end, kMtlSeparator.begin(), kMtlSeparator.end());
  const fs::path obj = writeInput("scene.obj", data, static_cast<std::size_t>(cut - data));
  if (cut == end) {
    std::error_code ec;
    fs::remove(workDir() / kMtlFile, ec);
  } else {
    const std::uint8_t* mtl = cut + kMtlSeparator.size();
    writeInput(kMtlFile, mtl, static_cast<std::size_t>(end - mtl));
  }
  return loadScene(obj, loadOptions()).warnings;
}

Warnings loadHdrInput(const std::uint8_t* data, std::size_t size) {
  loadEnvironmentMap(writeInput("sky.hdr", data, size));
  return {};
}

Warnings loadImageInput(const std::uint8_t* data, std::size_t size) {
  Image image;
  std::string why;
  Warnings warnings;
  MemoryBudget budget(memoryLimit(), "fuzz memory limit");
  if (!decodeTexture(data, size, "image", loadOptions(), budget, image, why, warnings)) {
    if (why.empty()) throw CheckFailure("decodeImage refused an image without a reason");
    throw Error("image: " + why);
  }
  // 0 x 0 passes: stb_image 2.27 reads a PNM of 0 x 0 pixels as an image (the texture lookup
  // treats an image without pixels as none).
  if (image.width < 0 || image.height < 0 ||
      image.rgba.size() !=
          static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4)
    throw CheckFailure("decodeImage returned " + std::to_string(image.width) + " x " +
                       std::to_string(image.height) + " pixels in " +
                       std::to_string(image.rgba.size()) + " bytes");
  return warnings;
}

}  // namespace lightbake::fuzz

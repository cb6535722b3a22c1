// What every fuzz target shares: a per-process folder (in /dev/shm when there is one) holding
// the fixed files that inputs may name, and the rule that a loader answers bad bytes with
// lightbake::Error and nothing else.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <lightbake/error.h>

namespace lightbake::fuzz {

// The fixed files beside every input. buf.bin is the buffer of test::makeQuadScene() (a quad:
// 4 positions, 4 normals, 4 UVs, 6 unsigned-short indices, each in its own 4-aligned view), so
// that seeds written by make_seeds with "uri": "buf.bin" read real data; tex.png (2x2 RGBA) and
// tex.jpg (8x8 RGB) are small valid textures.
inline constexpr const char* kBufferFile = "buf.bin";
inline constexpr const char* kPngFile = "tex.png";
inline constexpr const char* kJpegFile = "tex.jpg";
// An OBJ target input is the OBJ text, then this line, then the MTL text (written as m.mtl,
// which the OBJ part names with "mtllib m.mtl"). No separator: no m.mtl.
inline constexpr std::string_view kMtlSeparator = "\n#--mtl--\n";
inline constexpr const char* kMtlFile = "m.mtl";

std::vector<std::uint8_t> fixedBuffer();
std::vector<std::uint8_t> fixedPng();
std::vector<std::uint8_t> fixedJpeg();

// The process's folder, made on first use with the fixed files in it and removed at exit.
const std::filesystem::path& workDir();

// Writes `size` bytes to workDir()/name (replacing it) and returns the path.
std::filesystem::path writeInput(const std::string& name, const std::uint8_t* data,
                                 std::size_t size);

using Warnings = std::vector<std::string>;

// What a loader may take for one input (LoadOptions::memoryLimit): 32 MiB, so that a declared
// size the budget lets through and the loader then allocates anyway shows as an out-of-memory
// finding (make fuzz's -malloc_limit_mb is 512), and so that the largest decode it allows (about
// 6 Mpixel) stays well inside the 10 s timeout under the sanitizers (a 42-byte TGA declaring
// 53 Mpixel, within a 256 MiB budget, took longer). LIGHTBAKE_FUZZ_MEMORY_MB sets another.
std::uint64_t memoryLimit();

// What each target does with an input, throwing what the loader throws: fuzz_<target>.cpp runs
// it under expectOnlyErrors, make_seeds to check that every seed loads (without warnings). A
// decoded image that is not what decodeImage promises (8-bit RGBA matching its size) is a
// CheckFailure.
Warnings loadGltfInput(const std::uint8_t* data, std::size_t size);  // scene.gltf
Warnings loadGlbInput(const std::uint8_t* data, std::size_t size);   // scene.glb
Warnings loadObjInput(const std::uint8_t* data,
                      std::size_t size);  // scene.obj, kMtlSeparator, m.mtl
Warnings loadHdrInput(const std::uint8_t* data, std::size_t size);  // sky.hdr
// The image bytes to decodeTexture (the loaders' texture path, within memoryLimit() and
// LoadOptions' maxTextureSize); throws lightbake::Error with its reason when they do not decode.
Warnings loadImageInput(const std::uint8_t* data, std::size_t size);

// Runs `load`. lightbake::Error (and OptionsError) is bad input answered properly; anything else
// escapes to libFuzzer, which reports an uncaught exception as a crash.
template <typename Load>
void expectOnlyErrors(Load&& load) {
  try {
    load();
  } catch (const lightbake::Error&) {
  }
}

}  // namespace lightbake::fuzz

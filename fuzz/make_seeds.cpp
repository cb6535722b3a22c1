// Writes the fuzz targets' seed corpora from code: make_seeds OUT writes OUT/<target>/<seed>
// for each target of fuzz/CMakeLists.txt. Each seed is a small valid input that reaches one
// feature of its loader (the glTF ones through the tests' GltfBuilder), so that the fuzzers
// start inside the loaders rather than at their first check.
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"
#include "fuzz_util.h"
#include "image_writers.h"
#include "test_scenes.h"

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::vector<std::uint8_t>;
namespace test = lightbake::test;
namespace fz = lightbake::fuzz;

namespace {

void put(const fs::path& path, const Bytes& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("make_seeds: cannot write " + path.string());
}

void put(const fs::path& path, const std::string& text) {
  put(path, Bytes(text.begin(), text.end()));
}

// `b` written as .gltf (buffer in a data URI) and as .glb (buffer in the BIN chunk).
void putScene(const fs::path& out, const std::string& name, const test::GltfBuilder& b) {
  fs::create_directories(out / "gltf");
  fs::create_directories(out / "glb");
  b.writeGltf(out / "gltf" / (name + ".gltf"), /*embedBufferAsDataUri=*/true);
  b.writeGlb(out / "glb" / (name + ".glb"));
}

// The quad whose buffer is the fixed buf.bin beside every input.
test::GltfBuilder quadOnFixedBuffer() {
  test::GltfBuilder b = test::makeQuadScene();
  b.json()["buffers"] = json::array({{{"uri", fz::kBufferFile}, {"byteLength", b.bin.size()}}});
  return b;
}

test::GltfBuilder litCubeScene() {
  test::GltfBuilder b;
  const int glow = b.addMaterial(
      {{"emissiveFactor", {1.0, 0.5, 0.25}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4}}}}},
       {"doubleSided", true},
       {"alphaMode", "MASK"},
       {"alphaCutoff", 0.25}});
  const int cube = b.addMesh({test::makeCube(0.5f, glm::vec3(0.0f), glow)}, "cube");
  const int child = b.addNode({{"mesh", cube},
                               {"translation", {0, 1, 0}},
                               {"rotation", {0, 0.38268343, 0, 0.92387953}},
                               {"scale", {1, 2, 1}},
                               {"extras", {{"lightbake", {{"texelScale", 2}}}}}});
  const int parent = b.addNode(
      {{"children", {child}}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 2, 0, 0, 1}}});
  b.json()["cameras"] =
      json::array({{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}}}}});
  const int camera = b.addNode({{"camera", 0}, {"translation", {0, 1, 5}}});
  test::addLight(b, {{"type", "point"}, {"intensity", 20}, {"color", {1, 1, 1}}},
                 {{"translation", {0, 3, 0}}});
  test::addLight(b,
                 {{"type", "spot"}, {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}},
                 {{"translation", {1, 3, 0}}, {"extras", {{"lightbake", {{"radius", 0.1}}}}}});
  test::addLight(b, {{"type", "directional"}, {"intensity", 3}},
                 {{"rotation", {-0.7071, 0, 0, 0.7071}}});
  b.json()["extensionsUsed"] = {"KHR_lights_punctual", "KHR_materials_emissive_strength"};
  b.setSceneRoots({parent, camera, camera + 1, camera + 2, camera + 3});
  return b;
}

// A quad whose material's textures name the fixed files and a data URI.
test::GltfBuilder texturedQuad() {
  test::GltfBuilder b = test::makeQuadScene();
  const int png = b.addImage({{"uri", fz::kPngFile}});
  const int jpeg = b.addImage({{"uri", fz::kJpegFile}});
  const int inline_ =
      b.addImage({{"uri", "data:image/png;base64," + test::base64Encode(fz::fixedPng())}});
  b.json()["samplers"] = json::array({{{"wrapS", 33071}, {"wrapT", 33648}}});
  const int t0 = b.addTexture({{"source", png}, {"sampler", 0}});
  const int t1 = b.addTexture({{"source", jpeg}});
  const int t2 = b.addTexture({{"source", inline_}});
  test::setMaterialEverywhere(
      b, {{"pbrMetallicRoughness",
           {{"baseColorFactor", {1, 0.5, 0.5, 1}}, {"baseColorTexture", {{"index", t0}}}}},
          {"emissiveTexture", {{"index", t1}}},
          {"emissiveFactor", {1, 1, 1}},
          {"extensions", {{"MOZ_lightmap", {{"index", t2}, {"texCoord", 1}, {"intensity", 1}}}}}});
  return b;
}

// A quad whose base-colour image lies in a bufferView (of the GLB's BIN chunk).
test::GltfBuilder imageInBufferView() {
  test::GltfBuilder b = test::makeQuadScene();
  while (b.bin.size() % 4) b.bin.push_back(0);
  const Bytes png = fz::fixedPng();
  const std::size_t offset = b.bin.size();
  b.bin.insert(b.bin.end(), png.begin(), png.end());
  b.json()["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", png.size()}});
  const int view = static_cast<int>(b.json()["bufferViews"].size()) - 1;
  const int image = b.addImage({{"bufferView", view}, {"mimeType", "image/png"}});
  const int texture = b.addTexture({{"source", image}});
  test::setMaterialEverywhere(
      b, {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  return b;
}

void writeGltfSeeds(const fs::path& out) {
  quadOnFixedBuffer().writeGltf(out / "gltf" / "quad_fixed_buffer.gltf");
  putScene(out, "quad", test::makeQuadScene());
  putScene(out, "lit_cube", litCubeScene());
  putScene(out, "textured", texturedQuad());
  putScene(out, "image_view", imageInBufferView());
  putScene(out, "strips_fans", test::stripsAndFansScene());
  putScene(out, "mirrored", test::mirroredScene());
  putScene(out, "degenerate", test::degenerateScene());
  putScene(out, "instanced", test::instancedGridScene());
  putScene(out, "rich_attributes", test::makeRichAttributesScene().builder);
  test::GltfBuilder quantized;
  test::MeshData grid = test::makeGrid();
  grid.indexComponentType = test::kUnsignedByte;
  quantized.addNode({{"mesh", quantized.addMesh({grid, test::makeQuad(2.0f)}, "two")}});
  putScene(out, "two_primitives", quantized);
}

const std::string kTwoMaterialObj =
    "mtllib m.mtl\n"
    "o shapes\n"
    "v 0 0 0\nv 0 0 1\nv 1 0 1\nv 1 0 0\n"
    "v 3 0 0\nv 2.5 0 0.8\nv 3.5 0 1.5\nv 4.5 0 0.8\nv 4 0 0\n"
    "vn 0 1 0\n"
    "vt 0 0\nvt 0 1\nvt 1 1\nvt 1 0\n"
    "g left\nusemtl red\n"
    "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
    "g right\nusemtl blue\n"
    "f 5 6 7 8 9\n";

void writeObjSeeds(const fs::path& out) {
  const std::string sep(fz::kMtlSeparator);
  put(out / "obj" / "two_materials.obj",
      kTwoMaterialObj + sep + "newmtl red\nKd 0.8 0.1 0.1\n\nnewmtl blue\nKd 0.1 0.2 0.9\nd 1\n");
  put(out / "obj" / "textured.obj",
      "# a textured, glowing quad and a triangle with negative indices\n"
      "mtllib m.mtl\n"
      "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "vn 0 1 0\n"
      "usemtl tex\ns 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"
      "usemtl glow\nv 0 1 0\nv 1 1 0\nv 0 1 1\nf -3//1 -2//1 -1//1\n"
      "l 1 2\np 3\n" +
          sep +
          "newmtl tex\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nNs 10\nmap_Kd tex.png\nd 0.5\nillum 2\n"
          "newmtl glow\nKd 0.2 0.2 0.2\nKe 4 2 1\nmap_Ke tex.jpg\nTr 0\n");
  put(out / "obj" / "no_mtl.obj", "v 0 0 0\nv 1 0 0\nv 0 0 1\nv 1 0 1\nf 1 3 2\nf 2 3 4\n");
  std::string cube = "o cube\n";
  for (int i = 0; i < 8; ++i)
    cube += "v " + std::to_string(i & 1) + " " + std::to_string(i >> 1 & 1) + " " +
            std::to_string(i >> 2 & 1) + "\n";
  cube += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  put(out / "obj" / "cube.obj", cube + sep + "newmtl unused\nKd 1 1 1\n");
  std::string ngon = "v 0 0 0\n";
  for (int i = 0; i < 300; ++i)  // beyond the 255 corners tinyobjloader keeps in one byte
    ngon += "v " + std::to_string(std::cos(i * 0.0209)) + " 0 " +
            std::to_string(std::sin(i * 0.0209)) + "\n";
  ngon += "f";
  for (int i = 2; i <= 301; ++i) ngon += " " + std::to_string(i);
  put(out / "obj" / "ngon300.obj", ngon + "\n");
}

std::string hdrHeader(int width, int height) {
  return "#?RADIANCE\n# a sky\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=1.0\n\n-Y " +
         std::to_string(height) + " +X " + std::to_string(width) + "\n";
}

// RGBE of a colour ramp: pixel (x, y).
std::array<std::uint8_t, 4> rgbe(int x, int y) {
  return {static_cast<std::uint8_t>(40 + 10 * x), static_cast<std::uint8_t>(200 - 7 * y),
          static_cast<std::uint8_t>(90), static_cast<std::uint8_t>(128 + (x + y) % 3)};
}

void writeHdrSeeds(const fs::path& out) {
  {  // flat RGBE, 4 x 3 (too narrow for run-length records)
    std::string s = hdrHeader(4, 3);
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x)
        for (std::uint8_t c : rgbe(x, y)) s += static_cast<char>(c);
    put(out / "hdr" / "flat_4x3.hdr", s);
  }
  {  // flat RGBE, 16 x 2, signature #?RGBE, no FORMAT line
    std::string s = "#?RGBE\n\n-Y 2 +X 16\n";
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 16; ++x)
        for (std::uint8_t c : rgbe(x, y)) s += static_cast<char>(c);
    put(out / "hdr" / "flat_16x2.hdr", s);
  }
  {  // run-length records, 16 x 4: per channel a run of 8 and a literal of 8
    std::string s = hdrHeader(16, 4);
    for (int y = 0; y < 4; ++y) {
      s += "\x02\x02";
      s += static_cast<char>(0);
      s += static_cast<char>(16);
      for (int channel = 0; channel < 4; ++channel) {
        s += static_cast<char>(128 + 8);
        s += static_cast<char>(rgbe(0, y)[channel]);
        s += static_cast<char>(8);
        for (int x = 8; x < 16; ++x) s += static_cast<char>(rgbe(x, y)[channel]);
      }
    }
    put(out / "hdr" / "rle_16x4.hdr", s);
  }
}

// A pattern of w x h pixels of `channels` bytes.
Bytes pattern(int w, int h, int channels, int step) {
  Bytes pixels(static_cast<std::size_t>(w * h * channels));
  for (std::size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<std::uint8_t>(i * step);
  return pixels;
}

void writeImageSeeds(const fs::path& out) {
  put(out / "image" / "rgba_2x2.png", fz::fixedPng());
  put(out / "image" / "rgb_8x8.jpg", fz::fixedJpeg());
  put(out / "image" / "grey_5x3.jpg", fz::encodeJpeg(5, 3, 1, pattern(5, 3, 1, 5).data(), 75));
  put(out / "image" / "rgb_17x9.jpg", fz::encodeJpeg(17, 9, 3, pattern(17, 9, 3, 5).data(), 40));
  Bytes rgb(12 * 7 * 3, 77);
  put(out / "image" / "rgb_12x7.png", lightbake::encodePng(12, 7, 3, rgb.data()));
  Bytes grey(9 * 4, 200);
  put(out / "image" / "grey_9x4.png", lightbake::encodePng(9, 4, 1, grey.data()));
  put(out / "image" / "stored_3x3.png", test::solidPng(3, 3, {10, 20, 30, 255}));
  // stb_image's other formats, which an OBJ's map_Kd may hand it.
  put(out / "image" / "rgb_6x5.bmp", fz::encodeBmp(6, 5, 3, pattern(6, 5, 3, 13).data()));
  put(out / "image" / "rgba_6x5.tga", fz::encodeTga(6, 5, 4, pattern(6, 5, 4, 13).data()));
}

// Every seed must load: one that a loader refuses would only test its first check.
int checkSeeds(const fs::path& out) {
  const std::pair<const char*, fz::Warnings (*)(const std::uint8_t*, std::size_t)> targets[] = {
      {"gltf", fz::loadGltfInput},
      {"glb", fz::loadGlbInput},
      {"obj", fz::loadObjInput},
      {"hdr", fz::loadHdrInput},
      {"image", fz::loadImageInput}};
  int failures = 0;
  for (const auto& [target, load] : targets)
    for (const auto& entry : fs::directory_iterator(out / target)) {
      std::ifstream in(entry.path(), std::ios::binary);
      const Bytes bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      try {
        for (const std::string& warning : load(bytes.data(), bytes.size()))
          std::cerr << "make_seeds: seed " << entry.path().string() << ": " << warning << "\n";
      } catch (const std::exception& e) {
        std::cerr << "make_seeds: seed " << entry.path().string() << " does not load: " << e.what()
                  << "\n";
        ++failures;
      }
    }
  return failures;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seeds OUT_DIR\n";
    return 2;
  }
  const fs::path out = argv[1];
  try {
    for (const char* target : {"gltf", "glb", "obj", "hdr", "image"})
      fs::create_directories(out / target);
    writeGltfSeeds(out);
    writeObjSeeds(out);
    writeHdrSeeds(out);
    writeImageSeeds(out);
    if (checkSeeds(out) > 0) return 1;
  } catch (const std::exception& e) {
    std::cerr << "make_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

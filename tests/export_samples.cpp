// export_samples <out-dir>: writes glTF files exported by lightbake (light-map UVs, pages,
// MOZ_lightmap) into <out-dir>, so that the Khronos glTF-Validator can check them:
//
//   export_samples out && tests/run_validator.sh build out/*.glb out/*.gltf
//
// The source files each sample was exported from go to <out-dir>/sources/ (validate those too, to
// tell a broken test scene from an exporter bug). Every output is loaded again and must have the
// source's triangle count. Exit status 0 when every sample was written and loads, 1 otherwise.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/scene.h>

#include "test_scenes.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace lightbake;
using namespace lightbake::test;

// ---------------------------------------------------------------------------------------------
// A minimal PNG encoder (stored deflate blocks).

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  std::uint32_t crc = ~0u;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void putBE32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 3; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

void pngChunk(std::vector<std::uint8_t>& out, const char* type,
              const std::vector<std::uint8_t>& data) {
  putBE32(out, static_cast<std::uint32_t>(data.size()));
  std::vector<std::uint8_t> body(type, type + 4);
  body.insert(body.end(), data.begin(), data.end());
  out.insert(out.end(), body.begin(), body.end());
  putBE32(out, crc32(body.data(), body.size()));
}

// A `width` x `height` RGBA PNG, pixel (x, y) = rgba + (x, y, 0, 0) * 16.
std::vector<std::uint8_t> makePng(int width, int height, std::array<std::uint8_t, 4> rgba) {
  std::vector<std::uint8_t> raw;
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    for (int x = 0; x < width; ++x) {
      raw.push_back(static_cast<std::uint8_t>(rgba[0] + 16 * x));
      raw.push_back(static_cast<std::uint8_t>(rgba[1] + 16 * y));
      raw.push_back(rgba[2]);
      raw.push_back(rgba[3]);
    }
  }
  std::vector<std::uint8_t> z = {0x78, 0x01};
  std::size_t at = 0;
  do {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - at);
    z.push_back(at + n == raw.size() ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(n));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n));
    z.push_back(static_cast<std::uint8_t>(~n >> 8));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(at),
             raw.begin() + static_cast<std::ptrdiff_t>(at + n));
    at += n;
  } while (at < raw.size());
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  putBE32(z, (b << 16) | a);
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::vector<std::uint8_t> ihdr;
  putBE32(ihdr, static_cast<std::uint32_t>(width));
  putBE32(ihdr, static_cast<std::uint32_t>(height));
  ihdr.insert(ihdr.end(), {8, 6, 0, 0, 0});
  pngChunk(png, "IHDR", ihdr);
  pngChunk(png, "IDAT", z);
  pngChunk(png, "IEND", {});
  return png;
}

std::vector<std::vector<std::uint8_t>> pagePngs(int pages) {
  std::vector<std::vector<std::uint8_t>> out;
  for (int p = 0; p < pages; ++p)
    out.push_back(makePng(4, 4, {static_cast<std::uint8_t>(60 * p), 100, 200, 255}));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Geometry and UVs.

// A 3x3-vertex grid over [-1,1]^2 in XZ with a bump in the middle, facing +Y: 8 triangles.
MeshData makeGrid(int material = -1) {
  MeshData m;
  m.material = material;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const float x = float(i) - 1.0f, z = float(j) - 1.0f;
      m.positions.push_back({x, (i == 1 && j == 1) ? 0.5f : 0.0f, z});
      m.normals.push_back(glm::normalize(glm::vec3(-0.3f * x, 1.0f, -0.3f * z)));
      m.uv0.push_back({0.5f * float(i), 0.5f * float(j)});
    }
  for (std::uint32_t j = 0; j < 2; ++j)
    for (std::uint32_t i = 0; i < 2; ++i) {
      const std::uint32_t a = 3 * j + i, b = a + 1, c = a + 3, d = a + 4;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  return m;
}

glm::vec2 smoothUV(const glm::vec3& p) {
  return glm::vec2(0.5f + 0.04f * p.x + 0.01f * p.y, 0.5f + 0.04f * p.z - 0.01f * p.y);
}

LightmapUVs smoothUVs(const Scene& s) {
  LightmapUVs uvs;
  for (const glm::uvec3& t : s.triangles)
    for (int c = 0; c < 3; ++c) uvs.cornerUVs.push_back(smoothUV(s.positions[t[c]]));
  return uvs;
}

glm::vec2 cellUV(std::size_t cell, std::size_t cells, int c, glm::vec2 lo = glm::vec2(0.0f),
                 glm::vec2 hi = glm::vec2(1.0f)) {
  const std::size_t n = static_cast<std::size_t>(std::ceil(std::sqrt(double(cells))));
  const glm::vec2 size = (hi - lo) / static_cast<float>(n);
  const glm::vec2 origin = lo + size * glm::vec2(float(cell % n), float(cell / n));
  static const glm::vec2 kCorner[3] = {{0.1f, 0.1f}, {0.9f, 0.1f}, {0.1f, 0.9f}};
  return origin + size * kCorner[c];
}

LightmapUVs perTriangleUVs(const Scene& s) {
  LightmapUVs uvs;
  for (std::size_t t = 0; t < s.triangleCount(); ++t)
    for (int c = 0; c < 3; ++c) uvs.cornerUVs.push_back(cellUV(t, s.triangleCount(), c));
  return uvs;
}

// ---------------------------------------------------------------------------------------------
// Samples.

struct Sample {
  std::string name;    // output file name
  std::string source;  // source file name, in <out-dir>/sources
  std::function<void(const fs::path&)> writeSource;
  // Light-map UVs, pages and options for the loaded source.
  std::function<void(const Scene&, LightmapUVs&, ExportOptions&)> options;
};

void writeBuilder(const GltfBuilder& b, const fs::path& path) {
  if (path.extension() == ".glb")
    b.writeGlb(path);
  else
    b.writeGltf(path);
}

// Case 2: smooth UVs, so TEXCOORD_1 is added to the primitives as they are.
void smoothSource(const fs::path& path) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "grey"}});
  const int mesh =
      b.addMesh({makeCube(0.5f, glm::vec3(0, 1, 0), material), makeGrid(material)}, "two");
  b.addNode({{"mesh", mesh}, {"translation", {0.5, 0.0, -0.25}}, {"scale", {1.0, 2.0, 1.0}}});
  writeBuilder(b, path);
}

// Case 3: every triangle its own chart, so shared vertices are duplicated.
void perTriangleSource(const fs::path& path) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "grid"}});
  b.addNode({{"mesh", b.addMesh({makeGrid(material)}, "grid")},
             {"rotation", {0.0, 0.0, 0.258819, 0.9659258}}});
  writeBuilder(b, path);
}

// Case 4: a shared material over two pages, a material on one page, a primitive with no material.
void pagesSource(const fs::path& path) {
  GltfBuilder b;
  const int shared = b.addMaterial(
      {{"name", "shared"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.4, 0.6, 1.0}}}}});
  const int solo = b.addMaterial({{"name", "solo"}});
  const int cube = b.addMesh({makeCube(0.5f, glm::vec3(0, 0.5f, 0), shared)}, "cube");
  MeshData bare = makeGrid();
  for (glm::vec3& p : bare.positions) p.y += 3.0f;
  const int floor = b.addMesh({makeGrid(solo), bare}, "floor");
  b.json()["meshes"][cube]["primitives"][0]["extras"] = {{"keep", 1}};
  b.addNode({{"mesh", cube}});
  b.addNode({{"mesh", floor}, {"translation", {0.0, -1.0, 0.0}}});
  writeBuilder(b, path);
}

// Case 5: one mesh placed twice.
void instancingSource(const fs::path& path) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "grid"}});
  const int mesh = b.addMesh({makeGrid(material)}, "grid");
  b.addNode({{"name", "left"}, {"mesh", mesh}, {"translation", {-3.0, 0.0, 0.0}}});
  b.addNode({{"name", "right"}, {"mesh", mesh}, {"translation", {3.0, 0.0, 0.0}}});
  writeBuilder(b, path);
}

// Case 6: mirrored placements.
void mirroredSource(const fs::path& path) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "m"}});
  const int cube = b.addMesh({makeCube(0.5f, glm::vec3(0.0f), material)}, "cube");
  const int grid = b.addMesh({makeGrid(material)}, "grid");
  b.addNode({{"name", "mirrored"}, {"mesh", cube}, {"scale", {-1.0, 1.0, 1.0}}});
  b.addNode({{"name", "twice mirrored"},
             {"translation", {0.0, 3.0, 0.0}},
             {"scale", {-1.0, 1.0, 1.0}},
             {"children", {2}}});
  b.addNode({{"name", "child"}, {"mesh", grid}, {"scale", {1.0, 1.0, -2.0}}});
  b.addNode({{"name", "mirrored grid"},
             {"mesh", grid},
             {"translation", {4.0, 0.0, 0.0}},
             {"scale", {1.0, -1.0, 1.0}}});
  writeBuilder(b, path);
}

// Case 7: strips, fans, non-indexed primitives, a primitive without normals.
void stripsSource(const fs::path& path) {
  std::vector<MeshData> prims;
  MeshData strip;
  for (int i = 0; i < 6; ++i) {
    strip.positions.push_back({0.5f * float(i / 2), 0.0f, float(i % 2)});
    strip.normals.push_back({0, 1, 0});
    strip.uv0.push_back({0.1f * float(i), 0.5f});
  }
  strip.indices = {0, 1, 2, 3, 4, 5};
  strip.mode = kModeTriangleStrip;
  prims.push_back(strip);
  MeshData stripFlat = strip;
  for (glm::vec3& p : stripFlat.positions) p.y += 1.0f;
  stripFlat.indices.clear();
  prims.push_back(stripFlat);
  MeshData fan;
  fan.positions.push_back({0, 2, 0});
  for (int i = 0; i < 4; ++i) {
    const float a = 3.14159265f * float(i) / 3.0f;
    fan.positions.push_back({std::cos(a), 2.0f, std::sin(a)});
  }
  fan.normals.assign(5, glm::vec3(0, 1, 0));
  fan.indices = {0, 4, 3, 2, 1};
  fan.mode = kModeTriangleFan;
  prims.push_back(fan);
  MeshData list;
  list.positions = {{0, 3, 0}, {0, 3, 1}, {1, 3, 0}, {1, 3, 0}, {0, 3, 1}, {1, 3, 1}};
  list.normals.assign(6, glm::vec3(0, 1, 0));
  list.uv0 = {{0, 0}, {0, 1}, {1, 0}, {1, 0}, {0, 1}, {1, 1}};
  prims.push_back(list);
  MeshData bare = makeGrid();
  bare.normals.clear();
  for (glm::vec3& p : bare.positions) p.y += 4.0f;
  prims.push_back(bare);
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "m"}});
  for (MeshData& p : prims) p.material = material;
  b.addNode({{"mesh", b.addMesh(prims, "mixed")}, {"translation", {0.25, 0.0, 0.0}}});
  writeBuilder(b, path);
}

// Attributes in every storage a rebuild must gather: interleaved in a second (data URI) buffer,
// sparse, normalized bytes with a byteStride, and a morph target.
void richSource(const fs::path& path) {
  const MeshData grid = makeGrid();
  const std::size_t n = grid.positions.size();
  GltfBuilder b;
  json& d = b.json();
  std::vector<std::uint8_t>& bin = b.buffer();
  std::vector<std::uint8_t> interleaved;
  for (std::size_t i = 0; i < n; ++i) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&grid.positions[i]);
    const auto* q = reinterpret_cast<const std::uint8_t*>(&grid.normals[i]);
    interleaved.insert(interleaved.end(), p, p + 12);
    interleaved.insert(interleaved.end(), q, q + 12);
  }
  d["buffers"] =
      json::array({json::object(),
                   {{"byteLength", interleaved.size()},
                    {"uri", "data:application/octet-stream;base64," + base64Encode(interleaved)}}});
  d["bufferViews"] = json::array({json{{"buffer", 1},
                                       {"byteOffset", 0},
                                       {"byteLength", interleaved.size()},
                                       {"byteStride", 24},
                                       {"target", 34962}}});
  auto view = [&](const void* data, std::size_t size, int target, int stride) {
    while (bin.size() % 4) bin.push_back(0);
    json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", size}};
    if (target) v["target"] = target;
    if (stride) v["byteStride"] = stride;
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin.insert(bin.end(), p, p + size);
    d["bufferViews"].push_back(v);
    return static_cast<int>(d["bufferViews"].size() - 1);
  };
  d["accessors"] = json::array();
  auto accessor = [&](json a) {
    d["accessors"].push_back(std::move(a));
    return static_cast<int>(d["accessors"].size() - 1);
  };
  const int position = accessor({{"bufferView", 0},
                                 {"componentType", kFloat},
                                 {"count", n},
                                 {"type", "VEC3"},
                                 {"min", {-1.0, 0.0, -1.0}},
                                 {"max", {1.0, 0.5, 1.0}}});
  const int normal = accessor({{"bufferView", 0},
                               {"byteOffset", 12},
                               {"componentType", kFloat},
                               {"count", n},
                               {"type", "VEC3"}});
  std::vector<std::uint16_t> indices(grid.indices.begin(), grid.indices.end());
  const int index = accessor({{"bufferView", view(indices.data(), indices.size() * 2, 34963, 0)},
                              {"componentType", kUnsignedShort},
                              {"count", indices.size()},
                              {"type", "SCALAR"}});
  const std::uint16_t sparseIndices[2] = {2, 7};
  const glm::vec2 sparseValues[2] = {{0.9f, 0.9f}, {0.8f, 0.1f}};
  const int uvBase = view(grid.uv0.data(), n * sizeof(glm::vec2), 34962, 0);
  const int sparseIndexView = view(sparseIndices, sizeof sparseIndices, 0, 0);
  const int sparseValueView = view(sparseValues, sizeof sparseValues, 0, 0);
  const int texcoord =
      accessor({{"bufferView", uvBase},
                {"componentType", kFloat},
                {"count", n},
                {"type", "VEC2"},
                {"sparse",
                 {{"count", 2},
                  {"indices", {{"bufferView", sparseIndexView}, {"componentType", kUnsignedShort}}},
                  {"values", {{"bufferView", sparseValueView}}}}}});
  std::vector<std::array<std::uint8_t, 4>> colours;
  for (std::size_t i = 0; i < n; ++i)
    colours.push_back({static_cast<std::uint8_t>(20 * i), static_cast<std::uint8_t>(255 - 20 * i),
                       static_cast<std::uint8_t>(7 * i), 0});
  const int colour = accessor({{"bufferView", view(colours.data(), n * 4, 34962, 4)},
                               {"componentType", kUnsignedByte},
                               {"normalized", true},
                               {"count", n},
                               {"type", "VEC3"}});
  std::vector<glm::vec3> moves;
  for (std::size_t i = 0; i < n; ++i) moves.push_back({0.0f, 0.1f * float(i), 0.0f});
  const float top = moves.back().y;
  const int target = accessor({{"bufferView", view(moves.data(), n * 12, 34962, 0)},
                               {"componentType", kFloat},
                               {"count", n},
                               {"type", "VEC3"},
                               {"min", {0.0, 0.0, 0.0}},
                               {"max", {0.0, top, 0.0}}});
  d["buffers"][0]["byteLength"] = bin.size();
  json primitive = {
      {"attributes",
       {{"POSITION", position}, {"NORMAL", normal}, {"TEXCOORD_0", texcoord}, {"COLOR_0", colour}}},
      {"indices", index},
      {"material", b.addMaterial({{"name", "rich"}})}};
  primitive["targets"] = json::array({json{{"POSITION", target}}});
  json mesh = {{"name", "rich"}, {"weights", {0.5}}};
  mesh["primitives"] = json::array({primitive});
  d["meshes"] = json::array({mesh});
  b.addNode({{"mesh", 0}, {"translation", {0.0, 1.0, 0.0}}});
  writeBuilder(b, path);
}

// Case 8: degenerate triangles (collinear, repeated index) among good ones.
void degenerateSource(const fs::path& path) {
  MeshData m = makeQuad(2.0f);
  m.positions.insert(m.positions.end(), {{-1, 0, 2}, {0, 0, 2}, {1, 0, 2}});
  m.normals.insert(m.normals.end(), 3, glm::vec3(0, 1, 0));
  m.uv0.insert(m.uv0.end(), 3, glm::vec2(0.5f));
  m.indices.insert(m.indices.end(), {4, 5, 6, 1, 1, 2});
  GltfBuilder b;
  m.material = b.addMaterial({{"name", "m"}});
  b.addNode({{"mesh", b.addMesh({m}, "quad with degenerates")}});
  writeBuilder(b, path);
}

// Case 9: a .gltf source with an external .bin, an external image and a data-URI image.
void texturedSource(const fs::path& path) {
  writeBytes(path.parent_path() / "textured_texture.png", makePng(2, 2, {10, 20, 30, 255}));
  GltfBuilder b;
  const int image = b.addImage({{"uri", "textured_texture.png"}});
  const int glow = b.addImage(
      {{"uri", "data:image/png;base64," + base64Encode(makePng(1, 2, {200, 100, 0, 255}))}});
  const int material =
      b.addMaterial({{"name", "textured"},
                     {"pbrMetallicRoughness",
                      {{"baseColorTexture", {{"index", b.addTexture({{"source", image}})}}}}},
                     {"emissiveTexture", {{"index", b.addTexture({{"source", glow}})}}},
                     {"emissiveFactor", {1.0, 1.0, 1.0}}});
  b.addNode({{"mesh", b.addMesh({makeGrid(material)}, "grid")}});
  writeBuilder(b, path);
}

// Case 11: OBJ + MTL, two materials, a quad and a pentagon.
void objSource(const fs::path& path) {
  writeText(path.parent_path() / "two.mtl",
            "newmtl red\nKd 0.8 0.1 0.1\n\nnewmtl blue\nKd 0.1 0.2 0.9\nd 1\n");
  writeText(path,
            "mtllib two.mtl\n"
            "o shapes\n"
            "v 0 0 0\nv 0 0 1\nv 1 0 1\nv 1 0 0\n"
            "v 3 0 0\nv 2.5 0 0.8\nv 3.5 0 1.5\nv 4.5 0 0.8\nv 4 0 0\n"
            "vn 0 1 0\n"
            "vt 0 0\nvt 0 1\nvt 1 1\nvt 1 0\n"
            "usemtl red\n"
            "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
            "usemtl blue\n"
            "f 5 6 7 8 9\n");
}

void onePage(const Scene&, LightmapUVs&, ExportOptions& options) {
  options.pagePngs = pagePngs(1);
}

void alternatePages(const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
  for (std::size_t t = 0; t < s.triangleCount(); ++t)
    uvs.trianglePage.push_back(static_cast<int>(t % 2));
  options.pagePngs = pagePngs(2);
}

std::vector<Sample> samples() {
  auto smooth = [](auto pages) {
    return [pages](const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
      uvs = smoothUVs(s);
      pages(s, uvs, options);
    };
  };
  auto perTriangle = [](auto pages) {
    return [pages](const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
      uvs = perTriangleUVs(s);
      pages(s, uvs, options);
    };
  };
  return {
      {"smooth_uvs.glb", "smooth.glb", smoothSource, smooth(onePage)},
      {"smooth_uvs_no_lightmap.glb", "smooth.glb", smoothSource,
       [](const Scene& s, LightmapUVs& uvs, ExportOptions&) { uvs = smoothUVs(s); }},
      {"per_triangle_uvs.glb", "per_triangle.glb", perTriangleSource, perTriangle(onePage)},
      {"pages.glb", "pages.glb", pagesSource,
       [](const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
         uvs = smoothUVs(s);
         for (std::size_t t = 0; t < s.triangleCount(); ++t) {
           const PrimitiveInstance& inst = s.instances[s.triangleInstance[t]];
           uvs.trianglePage.push_back(inst.mesh == 0 ? static_cast<int>(t % 2) : 1);
         }
         options.pagePngs = pagePngs(2);
         options.lightmapIntensity = 2.5f;
       }},
      {"pages_per_triangle.glb", "pages.glb", pagesSource, perTriangle(alternatePages)},
      {"instancing.glb", "instancing.glb", instancingSource,
       [](const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
         for (std::size_t t = 0; t < s.triangleCount(); ++t) {
           const PrimitiveInstance& inst = s.instances[s.triangleInstance[t]];
           for (int c = 0; c < 3; ++c) {
             if (inst.name == "left") {
               const glm::vec2 uv = smoothUV(s.positions[s.triangles[t][c]]);
               uvs.cornerUVs.push_back(glm::vec2(uv.x, 0.5f * uv.y));
             } else {
               uvs.cornerUVs.push_back(cellUV(t - inst.firstTriangle, inst.triangleCount, c,
                                              glm::vec2(0.0f, 0.5f), glm::vec2(1.0f)));
             }
           }
         }
         options.pagePngs = pagePngs(1);
       }},
      {"instancing_pages.glb", "instancing.glb", instancingSource, perTriangle(alternatePages)},
      {"mirrored.glb", "mirrored.glb", mirroredSource, perTriangle(onePage)},
      {"mirrored_smooth.glb", "mirrored.glb", mirroredSource, smooth(onePage)},
      {"strips_fans.glb", "strips_fans.glb", stripsSource, perTriangle(onePage)},
      {"strips_fans_pages.glb", "strips_fans.glb", stripsSource, perTriangle(alternatePages)},
      {"degenerate.glb", "degenerate.glb", degenerateSource, perTriangle(alternatePages)},
      {"rich_attributes_kept.glb", "rich.gltf", richSource, smooth(onePage)},
      {"rich_attributes.glb", "rich.gltf", richSource, perTriangle(alternatePages)},
      {"self_contained.gltf", "textured.gltf", texturedSource, perTriangle(alternatePages)},
      {"self_contained.glb", "textured.gltf", texturedSource, perTriangle(onePage)},
      {"obj.glb", "two.obj", objSource, perTriangle(onePage)},
      {"obj_pages.glb", "two.obj", objSource, perTriangle(alternatePages)},
      {"obj.gltf", "two.obj", objSource, smooth(alternatePages)},
  };
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: export_samples <out-dir>\n";
    return 2;
  }
  const fs::path out = argv[1];
  const fs::path sources = out / "sources";
  std::error_code ec;
  fs::create_directories(sources, ec);
  if (ec) {
    std::cerr << "cannot create " << sources << ": " << ec.message() << "\n";
    return 1;
  }
  int failures = 0;
  for (const Sample& sample : samples()) {
    try {
      const fs::path source = sources / sample.source;
      sample.writeSource(source);
      const Scene scene = loadScene(source);
      LightmapUVs uvs;
      ExportOptions options;
      sample.options(scene, uvs, options);
      options.uvs = &uvs;
      writeGltf(scene, out / sample.name, options);
      const Scene back = loadScene(out / sample.name);
      if (back.triangleCount() != scene.triangleCount() || back.texcoords1.empty()) {
        std::cerr << sample.name << ": re-imported with " << back.triangleCount()
                  << " triangles (source " << scene.triangleCount() << ")"
                  << (back.texcoords1.empty() ? ", without TEXCOORD_1" : "") << "\n";
        ++failures;
        continue;
      }
      std::cout << (out / sample.name).string() << "\n";
    } catch (const std::exception& e) {
      std::cerr << sample.name << ": " << e.what() << "\n";
      ++failures;
    }
  }
  return failures ? 1 : 0;
}

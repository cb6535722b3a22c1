// export_samples <out-dir>: writes glTF files exported by lightbake (light-map UVs, pages,
// MOZ_lightmap) into <out-dir>, so that the Khronos glTF-Validator can check them:
//
//   export_samples out && tests/run_validator.sh build out/*.glb out/*.gltf
//
// The source files each sample was exported from go to <out-dir>/sources/ (validate those too, to
// tell a broken test scene from an exporter bug). Every output is loaded again and must have the
// source's triangle count. Exit status 0 when every sample was written and loads, 1 otherwise.
#include <cstdint>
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
using namespace lightbake;
using namespace lightbake::test;

// A 4 x 4 PNG per page, each page its own colour.
std::vector<std::vector<std::uint8_t>> pagePngs(int pages) {
  std::vector<std::vector<std::uint8_t>> out;
  for (int p = 0; p < pages; ++p)
    out.push_back(solidPng(4, 4, {static_cast<std::uint8_t>(60 * p), 100, 200, 255}));
  return out;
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

// Case 2: smooth UVs, so TEXCOORD_1 is added to the primitives as they are.
void smoothSource(const fs::path& path) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "grey"}});
  const int mesh =
      b.addMesh({makeCube(0.5f, glm::vec3(0, 1, 0), material), makeGrid(material)}, "two");
  b.addNode({{"mesh", mesh}, {"translation", {0.5, 0.0, -0.25}}, {"scale", {1.0, 2.0, 1.0}}});
  b.write(path);
}

// Case 3: every triangle its own chart, so shared vertices are duplicated.
void perTriangleSource(const fs::path& path) {
  GltfBuilder b;
  const int material = b.addMaterial({{"name", "grid"}});
  b.addNode({{"mesh", b.addMesh({makeGrid(material)}, "grid")},
             {"rotation", {0.0, 0.0, 0.258819, 0.9659258}}});
  b.write(path);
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
  b.write(path);
}

// Writes `scene()` with the material `material` on every primitive.
std::function<void(const fs::path&)> withMaterial(GltfBuilder (*scene)(), std::string material) {
  return [scene, material](const fs::path& path) {
    GltfBuilder b = scene();
    setMaterialEverywhere(b, {{"name", material}});
    b.write(path);
  };
}

// Case 5: one mesh placed twice.
const auto instancingSource = withMaterial(instancedGridScene, "grid");
// Case 6: mirrored placements.
const auto mirroredSource = withMaterial(mirroredScene, "m");
// Case 7: strips, fans, non-indexed primitives, a primitive without normals.
const auto stripsSource = withMaterial(stripsAndFansScene, "m");
// Attributes in every storage a rebuild must gather: interleaved in a second (data URI) buffer,
// sparse, normalized bytes with a byteStride, and a morph target.
const auto richSource = withMaterial([] { return makeRichAttributesScene().builder; }, "rich");
// Case 8: degenerate triangles (collinear, repeated index) among good ones.
const auto degenerateSource = withMaterial(degenerateScene, "m");

// Case 9: a .gltf source with an external .bin, an external image and a data-URI image.
void texturedSource(const fs::path& path) {
  texturedScene(path.parent_path() / "textured_texture.png", solidPng(2, 2, {10, 20, 30, 255}),
                solidPng(1, 2, {200, 100, 0, 255}))
      .write(path);
}

// The same with its external image gone and the data-URI one cut short: the output must leave
// both out (no IO_ERROR for a URI that names nothing, no undecodable image).
void brokenTexturesSource(const fs::path& path) {
  GltfBuilder b = texturedScene(path.parent_path() / "broken_texture.png",
                                solidPng(2, 2, {10, 20, 30, 255}), {});
  const std::vector<std::uint8_t> png = solidPng(4, 4, {200, 100, 0, 255});
  b.json()["images"][1]["uri"] = "data:image/png;base64," + base64Encode(std::vector<std::uint8_t>(
                                                                png.begin(), png.begin() + 40));
  b.write(path);
  fs::remove(path.parent_path() / "broken_texture.png");
}

// Case 11: OBJ + MTL, two materials, a quad and a pentagon.
void objSource(const fs::path& path) {
  writeTwoMaterialObj(path);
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
      {"pages_validity.glb", "pages.glb", pagesSource,
       perTriangle([](const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
         alternatePages(s, uvs, options);
         // A validity mask per page (extras.lightbake.validityTexture), one grey level each.
         for (std::uint8_t level : {255, 128})
           options.pageValidityPngs.push_back(solidPng(4, 4, {level, level, level, 255}));
       })},
      {"instancing.glb", "instancing.glb", instancingSource,
       [](const Scene& s, LightmapUVs& uvs, ExportOptions& options) {
         uvs = splitInstanceUVs(s);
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
      {"broken_textures.glb", "broken_textures.gltf", brokenTexturesSource, perTriangle(onePage)},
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

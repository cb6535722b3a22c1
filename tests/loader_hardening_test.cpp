// Loader hardening: an image's bufferView checked before any decoder reads it, every file an
// input names resolved with symlinks followed and kept inside the model's folder, and OBJ
// polygons of more corners than tinyobjloader's one-byte count. Each hostile file is built here.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/scene.h>

#include "load_error.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

class LoaderHardening : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }

  // Makes `link` a symlink to `target`; skips the test where the file system has none.
  void link(const fs::path& target, const fs::path& link) {
    std::error_code ec;
    fs::create_symlink(target, link, ec);
    if (ec) GTEST_SKIP() << "no symlinks here: " << ec.message();
  }

  fs::path dir_;
};

// ---------------------------------------------------------------------------------------------
// An image stored in a bufferView.

// The quad scene with a textured material whose image is the 1x1 PNG, appended to the buffer
// and named by bufferViews[returned index].
GltfBuilder quadWithBufferViewImage(std::size_t& view) {
  GltfBuilder b = makeQuadScene();
  while (b.bin.size() % 4 != 0) b.bin.push_back(0);
  const std::size_t offset = b.bin.size();
  b.bin.insert(b.bin.end(), kPng1x1.begin(), kPng1x1.end());
  view = b.json()["bufferViews"].size();
  b.json()["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", kPng1x1.size()}});
  b.json()["images"] = {{{"bufferView", view}, {"mimeType", "image/png"}}};
  b.json()["textures"] = {{{"source", 0}}};
  b.json()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  for (auto& mesh : b.json()["meshes"])
    for (auto& primitive : mesh["primitives"]) primitive["material"] = 0;
  return b;
}

TEST_F(LoaderHardening, ImageBufferViewControlLoads) {
  for (const char* ext : {".glb", ".gltf"}) {
    std::size_t view = 0;
    const GltfBuilder b = quadWithBufferViewImage(view);
    const fs::path path = dir_ / (std::string("control") + ext);
    b.write(path);
    const Scene s = loadScene(path);
    ASSERT_EQ(s.images.size(), 1u) << ext;
    EXPECT_EQ(s.images[0].width, 1) << ext;
    EXPECT_EQ(s.images[0].height, 1) << ext;
  }
}

// A view that starts inside the buffer and ends a few bytes past it, one that starts just past
// the end (what tinygltf handed the decoder as heap bytes beyond the buffer), and one far past.
TEST_F(LoaderHardening, ImageBufferViewPastBufferEndIsRefused) {
  for (const char* ext : {".glb", ".gltf"}) {
    for (const std::uint64_t past : {std::uint64_t(8), std::uint64_t(kPng1x1.size()) + 4,
                                     std::uint64_t(1) << 40, std::uint64_t(1) << 62}) {
      std::size_t view = 0;
      GltfBuilder b = quadWithBufferViewImage(view);
      const std::uint64_t size = b.bin.size();
      b.json()["bufferViews"][view]["byteOffset"] = size - kPng1x1.size() + past;
      const fs::path path = dir_ / ("past" + std::to_string(past) + ext);
      b.write(path);
      const std::string message = loadError(path);
      EXPECT_TRUE(contains(message, path.filename().string())) << message;
      EXPECT_TRUE(contains(message, "images[0]")) << message;
      EXPECT_TRUE(contains(message, "bufferViews[" + std::to_string(view) + "]")) << message;
      EXPECT_TRUE(contains(message, "runs past the end of buffers[0]")) << message;
    }
  }
}

TEST_F(LoaderHardening, ImageBufferViewLengthPastBufferEndIsRefused) {
  std::size_t view = 0;
  GltfBuilder b = quadWithBufferViewImage(view);
  b.json()["bufferViews"][view]["byteLength"] = std::uint64_t(1) << 63;
  b.write(dir_ / "long.glb");
  const std::string message = loadError(dir_ / "long.glb");
  EXPECT_TRUE(contains(message, "runs past the end of buffers[0]")) << message;
}

// A data URI buffer, and an external .bin cut short: the view fits byteLength but not the
// bytes the file holds, which is what a decoder would read.
TEST_F(LoaderHardening, ImageBufferViewPastTheDataItHoldsIsRefused) {
  std::size_t view = 0;
  GltfBuilder b = quadWithBufferViewImage(view);
  b.write(dir_ / "embedded.gltf", /*embedBufferAsDataUri=*/true);
  EXPECT_EQ(loadScene(dir_ / "embedded.gltf").images.at(0).width, 1);
  b.json()["bufferViews"][view]["byteOffset"] = b.bin.size();
  b.write(dir_ / "embedded_past.gltf", true);
  std::string message = loadError(dir_ / "embedded_past.gltf");
  EXPECT_TRUE(contains(message, "images[0]") && contains(message, "runs past")) << message;

  b = quadWithBufferViewImage(view);
  b.write(dir_ / "short.gltf");
  std::vector<uint8_t> bin = readBytes(dir_ / "short.bin");
  bin.resize(bin.size() - 16);
  writeBytes(dir_ / "short.bin", bin);
  message = loadError(dir_ / "short.gltf");
  EXPECT_TRUE(contains(message, "images[0]") &&
              contains(message, "buffers[0], which holds " + std::to_string(bin.size())))
      << message;
}

TEST_F(LoaderHardening, ImageNamesMissingViewOrBuffer) {
  std::size_t view = 0;
  GltfBuilder b = quadWithBufferViewImage(view);
  b.json()["images"][0]["bufferView"] = 99;
  b.write(dir_ / "no_view.glb");
  std::string message = loadError(dir_ / "no_view.glb");
  EXPECT_TRUE(contains(message, "images[0].bufferView is 99")) << message;
  b.json()["images"][0]["bufferView"] = view;
  b.json()["bufferViews"][view]["buffer"] = 7;
  b.write(dir_ / "no_buffer.glb");
  message = loadError(dir_ / "no_buffer.glb");
  EXPECT_TRUE(contains(message, "names buffers[7]")) << message;
  b.json()["bufferViews"][view]["buffer"] = -1;
  b.write(dir_ / "negative_buffer.glb");
  message = loadError(dir_ / "negative_buffer.glb");
  EXPECT_TRUE(contains(message, "bufferViews[" + std::to_string(view) + "].buffer")) << message;
}

// ---------------------------------------------------------------------------------------------
// Files named by the input, resolved with symlinks followed.

const char* const kOutsideFolder = "outside the model's folder";

// A textured quad OBJ using material "m" from `mtllib`, and an MTL whose "m" has map_Kd
// `texture`.
void writeQuadObj(const fs::path& obj, const std::string& mtllib) {
  writeText(obj, "mtllib " + mtllib +
                     "\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                     "usemtl m\nf 1/1 2/2 3/3 4/4\n");
}
void writeMtl(const fs::path& mtl, const std::string& texture) {
  writeText(mtl, "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd " + texture + "\n");
}

TEST_F(LoaderHardening, ObjMtllibSymlinkToFileOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  writeMtl(dir_ / "outside.mtl", "");
  link(dir_ / "outside.mtl", dir_ / "model" / "m.mtl");
  writeQuadObj(dir_ / "model" / "quad.obj", "m.mtl");
  const std::string message = loadError(dir_ / "model" / "quad.obj");
  EXPECT_TRUE(contains(message, "quad.obj: line 1: mtllib \"m.mtl\"")) << message;
  EXPECT_TRUE(contains(message, kOutsideFolder)) << message;
}

TEST_F(LoaderHardening, ObjMtllibThroughFolderSymlinkOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  fs::create_directories(dir_ / "elsewhere");
  writeMtl(dir_ / "elsewhere" / "m.mtl", "");
  link(dir_ / "elsewhere", dir_ / "model" / "sub");
  writeQuadObj(dir_ / "model" / "quad.obj", "sub/m.mtl");
  const std::string message = loadError(dir_ / "model" / "quad.obj");
  EXPECT_TRUE(contains(message, "mtllib \"sub/m.mtl\"") && contains(message, kOutsideFolder))
      << message;
}

// tinyobjloader splits mtllib names at spaces only, with a backslash escaping one; the check
// sees the names it opens.
TEST_F(LoaderHardening, ObjMtllibEscapedSpaceSymlinkOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  writeMtl(dir_ / "outside.mtl", "");
  link(dir_ / "outside.mtl", dir_ / "model" / "a b.mtl");
  writeQuadObj(dir_ / "model" / "quad.obj", "a\\ b.mtl");
  const std::string message = loadError(dir_ / "model" / "quad.obj");
  EXPECT_TRUE(contains(message, "mtllib \"a b.mtl\"") && contains(message, kOutsideFolder))
      << message;
}

// A texture outside the folder is ignored with a warning, as one named "../x.png" always was.
void expectTextureRefused(const fs::path& obj, const std::string& texture) {
  const Scene s = loadScene(obj);
  EXPECT_TRUE(s.images.empty()) << "the outside texture was read";
  bool warned = false;
  for (const std::string& w : s.warnings) {
    std::cout << "[  warning ] " << w << "\n";
    warned = warned || (contains(w, "texture \"" + texture + "\"") && contains(w, kOutsideFolder));
  }
  EXPECT_TRUE(warned) << "no warning says " << texture << " lies outside the model's folder";
}

TEST_F(LoaderHardening, ObjTextureSymlinkToFileOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  writeBytes(dir_ / "outside.png", kPng1x1);
  link(dir_ / "outside.png", dir_ / "model" / "t.png");
  writeMtl(dir_ / "model" / "m.mtl", "t.png");
  writeQuadObj(dir_ / "model" / "quad.obj", "m.mtl");
  expectTextureRefused(dir_ / "model" / "quad.obj", "t.png");
}

TEST_F(LoaderHardening, ObjTextureThroughFolderSymlinkOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  fs::create_directories(dir_ / "elsewhere");
  writeBytes(dir_ / "elsewhere" / "t.png", kPng1x1);
  link(dir_ / "elsewhere", dir_ / "model" / "textures");
  writeMtl(dir_ / "model" / "m.mtl", "textures/t.png");
  writeQuadObj(dir_ / "model" / "quad.obj", "m.mtl");
  expectTextureRefused(dir_ / "model" / "quad.obj", "textures/t.png");
}

// Links that stay inside the folder are followed; so is a link to the model's folder itself.
TEST_F(LoaderHardening, ObjSymlinksInsideTheFolderWork) {
  fs::create_directories(dir_ / "model" / "real");
  writeBytes(dir_ / "model" / "real" / "t.png", kPng1x1);
  writeMtl(dir_ / "model" / "real" / "m.mtl", "tex/t.png");
  link(dir_ / "model" / "real", dir_ / "model" / "tex");
  link(dir_ / "model" / "real" / "m.mtl", dir_ / "model" / "link.mtl");
  writeQuadObj(dir_ / "model" / "quad.obj", "link.mtl");
  link(dir_ / "model", dir_ / "alias");
  for (const fs::path& obj : {dir_ / "model" / "quad.obj", dir_ / "alias" / "quad.obj"}) {
    const Scene s = loadScene(obj);
    ASSERT_EQ(s.materials.size(), 1u) << obj;
    ASSERT_EQ(s.images.size(), 1u) << obj;
    EXPECT_EQ(s.images[0].width, 1);
    EXPECT_EQ(s.materials[0].baseColorTexture.image, 0);
  }
}

TEST_F(LoaderHardening, GltfBufferSymlinkToFileOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  GltfBuilder b = makeQuadScene();
  writeBytes(dir_ / "outside.bin", b.bin);
  link(dir_ / "outside.bin", dir_ / "model" / "data.bin");
  b.json()["buffers"][0]["uri"] = "data.bin";
  b.write(dir_ / "model" / "quad.gltf");
  const std::string message = loadError(dir_ / "model" / "quad.gltf");
  EXPECT_TRUE(contains(message, "quad.gltf: buffers[0].uri \"data.bin\"")) << message;
  EXPECT_TRUE(contains(message, kOutsideFolder)) << message;
  EXPECT_FALSE(contains(message, "not found")) << message;
}

TEST_F(LoaderHardening, GltfImageThroughFolderSymlinkOutsideIsRefused) {
  fs::create_directories(dir_ / "model");
  fs::create_directories(dir_ / "elsewhere");
  writeBytes(dir_ / "elsewhere" / "t.png", kPng1x1);
  link(dir_ / "elsewhere", dir_ / "model" / "textures");
  GltfBuilder b = texturedScene(dir_ / "elsewhere" / "t.png", kPng1x1, kPng1x1);
  b.json()["images"][0]["uri"] = "textures/t.png";
  b.write(dir_ / "model" / "textured.glb");
  const std::string message = loadError(dir_ / "model" / "textured.glb");
  EXPECT_TRUE(contains(message, "images[0].uri \"textures/t.png\"")) << message;
  EXPECT_TRUE(contains(message, kOutsideFolder)) << message;
}

TEST_F(LoaderHardening, GltfSymlinksInsideTheFolderWork) {
  fs::create_directories(dir_ / "model" / "real");
  writeBytes(dir_ / "model" / "real" / "t.png", kPng1x1);
  link(dir_ / "model" / "real", dir_ / "model" / "textures");
  GltfBuilder b = texturedScene(dir_ / "model" / "real" / "t.png", kPng1x1, kPng1x1);
  b.json()["images"][0]["uri"] = "textures/t.png";
  writeBytes(dir_ / "model" / "real" / "data.bin", b.bin);
  link(dir_ / "model" / "real" / "data.bin", dir_ / "model" / "data.bin");
  b.json()["buffers"][0]["uri"] = "data.bin";
  b.write(dir_ / "model" / "textured.gltf");
  const Scene s = loadScene(dir_ / "model" / "textured.gltf");
  ASSERT_EQ(s.images.size(), 2u);
  EXPECT_EQ(s.images[0].width, 1);
  EXPECT_GT(s.triangleCount(), 0u);
}

// ---------------------------------------------------------------------------------------------
// OBJ polygons of more than 255 corners.

// "f" lines of a regular `n`-gon of radius 1 around (cx, 0, 0) in the z = 0 plane, its
// vertices appended to `vertices` (numbered from `first`, 1-based).
std::string polygon(int n, double cx, int first, std::string& vertices) {
  std::string face = "f";
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    vertices +=
        "v " + std::to_string(cx + std::cos(a)) + " " + std::to_string(std::sin(a)) + " 0\n";
    face += " " + std::to_string(first + i);
  }
  return face + "\n";
}

double triangleArea(const Scene& s, std::size_t t) {
  const glm::dvec3 a(s.positions[s.triangles[t].x]), b(s.positions[s.triangles[t].y]),
      c(s.positions[s.triangles[t].z]);
  return 0.5 * glm::length(glm::cross(b - a, c - a));
}

// The area of every surface, by surface ID.
std::vector<double> surfaceAreas(const Scene& s) {
  std::vector<double> area;
  for (std::size_t t = 0; t < s.triangleCount(); ++t) {
    const std::uint32_t id = s.triangleSurface[t];
    if (area.size() <= id) area.resize(id + 1, 0.0);
    area[id] += triangleArea(s, t);
  }
  return area;
}

double regularPolygonArea(int n) {
  return 0.5 * n * std::sin(2.0 * M_PI / n);
}

TEST_F(LoaderHardening, Obj300GonThenTriangle) {
  std::string vertices;
  const std::string big = polygon(300, 0.0, 1, vertices);
  vertices += "v 5 0 0\nv 6 0 0\nv 5 1 0\n";
  writeText(dir_ / "ngon.obj", vertices + big + "f 301 302 303\n");
  const Scene s = loadScene(dir_ / "ngon.obj");
  EXPECT_EQ(s.triangleCount(), 298u + 1u);
  const std::vector<double> area = surfaceAreas(s);
  ASSERT_EQ(area.size(), 2u);
  EXPECT_NEAR(area[0], regularPolygonArea(300), 1e-4);
  EXPECT_NEAR(area[1], 0.5, 1e-6);
}

// 256 corners is a count of 0 in one byte; 600 wraps twice. Across groups and materials, with
// relative indices, each face must still be read whole.
TEST_F(LoaderHardening, ObjLargePolygonsAcrossGroups) {
  std::string vertices;
  std::string faces = "g first\n" + polygon(256, 0.0, 1, vertices);
  faces += "f 1 2 3\ng second\nusemtl none\n" + polygon(600, 3.0, 257, vertices);
  vertices += "v 9 0 0\nv 10 0 0\nv 9 1 0\n";
  faces += "f -3 -2 -1\n";
  writeText(dir_ / "groups.obj", vertices + faces);
  const Scene s = loadScene(dir_ / "groups.obj");
  EXPECT_EQ(s.triangleCount(), 254u + 1u + 598u + 1u);
  const std::vector<double> area = surfaceAreas(s);
  ASSERT_EQ(area.size(), 4u);
  EXPECT_NEAR(area[0], regularPolygonArea(256), 1e-4);
  EXPECT_NEAR(area[2], regularPolygonArea(600), 1e-4);
  EXPECT_NEAR(area[3], 0.5, 1e-6);
}

TEST_F(LoaderHardening, ObjHugePolygonIsRefusedNamingTheLine) {
  std::string vertices;
  const std::string big = polygon(5000, 0.0, 1, vertices);
  writeText(dir_ / "huge.obj", "# a polygon too large to triangulate quickly\n" + vertices + big);
  const std::string message = loadError(dir_ / "huge.obj");
  EXPECT_TRUE(contains(message, "huge.obj: line 5002: a face of 5000 corners")) << message;
}

}  // namespace
}  // namespace lightbake::test

// Memory budgets (memory.h): sizes that files and options declare are checked before anything is
// allocated for them, and refused with a message naming the element and the size. Each hostile
// input is built here, with a small limit so that a refusal shows without taking the memory.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/bake.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/memory.h>
#include <lightbake/pack.h>
#include <lightbake/scene.h>

#include "cli_util.h"
#include "core/image.h"
#include "core/memory_budget.h"
#include "load_error.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;

constexpr std::uint64_t kMiB = std::uint64_t(1) << 20;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// loadError within a memory limit of `limit` bytes.
std::string loadError(const fs::path& path, std::uint64_t limit) {
  LoadOptions options;
  options.memoryLimit = limit;
  return test::loadError(path, options);
}

class MemoryBudgets : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { removeTempDirUnlessFailed(dir_, HasFailure()); }
  fs::path dir_;
};

TEST(MemoryBudget, ChargesUpToItsLimitAndNamesWhatPassesIt) {
  MemoryBudget budget(100, "LoadOptions::memoryLimit");
  budget.charge(60, "first");
  budget.checkTransient(40, "a moment");  // exactly the limit: fits
  EXPECT_EQ(budget.charged(), 60u);
  try {
    budget.charge(41, "file.gltf: meshes[3]");
    FAIL() << "41 more bytes passed a limit of 100 with 60 held";
  } catch (const Error& e) {
    EXPECT_TRUE(contains(e.what(), "file.gltf: meshes[3]")) << e.what();
    EXPECT_TRUE(contains(e.what(), "LoadOptions::memoryLimit")) << e.what();
    EXPECT_TRUE(contains(e.what(), "41 bytes")) << e.what();
  }
  EXPECT_EQ(budget.charged(), 60u);  // a refused charge is not recorded
}

TEST(MemoryBudget, SizesSaturateInsteadOfWrapping) {
  const std::uint64_t huge = std::uint64_t(1) << 62;
  EXPECT_EQ(saturatingMultiply(huge, 12), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(saturatingAdd(std::numeric_limits<std::uint64_t>::max() - 1, 5),
            std::numeric_limits<std::uint64_t>::max());
  MemoryBudget budget(std::uint64_t(1) << 40, "limit");
  EXPECT_THROW(budget.charge(saturatingMultiply(huge, 12), "wrapped"), Error);
}

TEST(MemoryBudget, DefaultIsAFractionOfThisMachinesMemory) {
  const std::uint64_t limit = defaultMemoryLimit();
  EXPECT_GT(limit, 64 * kMiB);
  EXPECT_EQ(effectiveMemoryLimit(0), limit);
  EXPECT_EQ(effectiveMemoryLimit(5 * kMiB), 5 * kMiB);
  EXPECT_EQ(formatBytes(1536 * kMiB), "1.50 GiB");
  EXPECT_EQ(formatBytes(512), "512 bytes");
}

TEST(MemoryBudget, CommandLineSizes) {
  std::uint64_t bytes = 0;
  EXPECT_TRUE(cli::parseByteSize("512M", bytes));
  EXPECT_EQ(bytes, 512 * kMiB);
  EXPECT_TRUE(cli::parseByteSize("1.5g", bytes));
  EXPECT_EQ(bytes, 1536 * kMiB);
  EXPECT_TRUE(cli::parseByteSize("16GiB", bytes));
  EXPECT_EQ(bytes, std::uint64_t(16) << 30);
  EXPECT_TRUE(cli::parseByteSize("2097152", bytes));
  EXPECT_EQ(bytes, 2 * kMiB);
  for (const char* bad : {"", "5Q", "-1G", "100", "0", "nanG", "1e30T", "G"})
    EXPECT_FALSE(cli::parseByteSize(bad, bytes)) << bad;
}

TEST_F(MemoryBudgets, IndexCountsPastAnyMemoryAreRefusedNotThrownAsLengthErrors) {
  for (const std::uint64_t count : {std::uint64_t(1) << 62, std::uint64_t(4'000'000'000)}) {
    GltfBuilder b = makeQuadScene();
    b.json()["accessors"][b.refs(0).indices]["count"] = count;
    const fs::path path = dir_ / ("indices" + std::to_string(count) + ".gltf");
    b.write(path);
    // The default limit: whatever this machine has, such a count is past it.
    const std::string message = loadError(path, 0);
    EXPECT_TRUE(contains(message, "the scene its nodes place")) << message;
    EXPECT_TRUE(contains(message, path.string())) << message;
  }
}

TEST_F(MemoryBudgets, AMeshPlacedByThousandsOfNodesIsRefusedBeforeAnyIsRead) {
  GltfBuilder b;
  b.addMesh({gridPlane(16, 16, 0.1f)});  // 512 triangles, 289 vertices
  std::vector<int> roots;
  for (int i = 0; i < 4096; ++i)
    roots.push_back(b.addNode({{"mesh", 0}, {"translation", {2.0 * i, 0, 0}}}));
  b.setSceneRoots(roots);
  const fs::path path = dir_ / "instances.gltf";
  b.write(path);
  // 4096 x 289 vertices and 4096 x 512 triangles: about 220 MB as a scene.
  const std::string message = loadError(path, 64 * kMiB);
  EXPECT_TRUE(contains(message, "1183744 vertices, 2097152 triangles")) << message;
  EXPECT_TRUE(contains(message, "past the memory limit of 64.0 MiB")) << message;
  // Within a limit that holds it, the same file loads whole.
  LoadOptions roomy;
  roomy.memoryLimit = 2048 * kMiB;
  EXPECT_EQ(loadScene(path, roomy).triangleCount(), 4096u * 512u);
}

TEST_F(MemoryBudgets, ABufferFileLargerThanTheLimitIsRefusedBeforeItIsRead) {
  GltfBuilder b = makeQuadScene();
  const std::uint64_t size = std::uint64_t(1) << 30;
  {
    std::ofstream big(dir_ / "big.bin", std::ios::binary);
    big.write(reinterpret_cast<const char*>(b.buffer().data()),
              static_cast<std::streamsize>(b.buffer().size()));
  }
  fs::resize_file(dir_ / "big.bin", size);  // sparse: no disk taken
  b.json()["buffers"][0]["uri"] = "big.bin";
  b.json()["buffers"][0]["byteLength"] = size;
  const fs::path path = dir_ / "bigbuffer.gltf";
  b.write(path);
  const std::string message = loadError(path, 256 * kMiB);
  EXPECT_TRUE(contains(message, "its buffers would take about 1.00 GiB")) << message;
}

// kPng1x1 with its header's width and height replaced (stb_image reads them before the data).
std::vector<std::uint8_t> pngDeclaring(std::uint32_t width, std::uint32_t height) {
  std::vector<std::uint8_t> png = kPng1x1;
  for (int k = 0; k < 4; ++k) {
    png[16 + k] = static_cast<std::uint8_t>(width >> (24 - 8 * k));
    png[20 + k] = static_cast<std::uint8_t>(height >> (24 - 8 * k));
  }
  return png;
}

TEST_F(MemoryBudgets, ATextureIsSizedFromItsHeaderBeforeItIsDecoded) {
  writeBytes(dir_ / "wide.png", pngDeclaring(8000, 8000));
  GltfBuilder b = texturedScene(dir_ / "wide.png", pngDeclaring(8000, 8000), kPng1x1);
  const fs::path path = dir_ / "wide.gltf";
  b.write(path);
  // Decoding it takes 8000 x 8000 x 4 bytes, and a quarter of that more for its first halving
  // (it is larger than maxTextureSize): 305 MiB.
  const std::string message = loadError(path, 128 * kMiB);
  EXPECT_TRUE(contains(message, "8000 x 8000 pixels, decoded would take about 305 MiB")) << message;
}

TEST_F(MemoryBudgets, ATextureOfMoreThan2To28PixelsIsNotDecodedWhateverTheLimit) {
  // A GIF header (stb_image's own size checks let GIFs of this size through) of 20000 x 20000
  // pixels, named by an OBJ's material. Within a 64 MiB budget: without the pixel cap, the
  // budget would refuse the load with an Error; with it, the texture is dropped with a warning.
  std::vector<std::uint8_t> gif = {'G', 'I', 'F', '8', '9', 'a', 0x20, 0x4E, 0x20, 0x4E, 0, 0, 0};
  writeBytes(dir_ / "huge.gif", gif);
  {
    std::ofstream(dir_ / "huge.mtl") << "newmtl m\nmap_Kd huge.gif\n";
    std::ofstream(dir_ / "huge.obj") << "mtllib huge.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                        "vt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n";
  }
  LoadOptions options;
  options.memoryLimit = 64 * kMiB;
  const Scene scene = loadScene(dir_ / "huge.obj", options);
  bool warned = false;
  for (const std::string& w : scene.warnings)
    warned = warned || contains(w, "declares 20000 x 20000 pixels, more than the 2^28");
  EXPECT_TRUE(warned);
  EXPECT_TRUE(scene.images.empty());
}

TEST_F(MemoryBudgets, LargeTexturesAreHalvedUntilTheyFit) {
  // 64 x 32: left half red, right half blue, and a black/white checker in the top-left 2 x 2.
  const int w = 64, h = 32;
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &rgba[(static_cast<std::size_t>(y) * w + x) * 4];
      p[0] = x < w / 2 ? 255 : 0;
      p[1] = 0;
      p[2] = x < w / 2 ? 0 : 255;
      p[3] = 255;
    }
  for (int k = 0; k < 4; ++k) {
    const std::uint8_t v = (k == 0 || k == 3) ? 255 : 0;
    std::uint8_t* p = &rgba[(static_cast<std::size_t>(k / 2) * w + k % 2) * 4];
    p[0] = p[1] = p[2] = v;
  }
  const std::vector<std::uint8_t> png = encodePng(w, h, 4, rgba.data());
  writeBytes(dir_ / "tex.png", png);
  GltfBuilder b = texturedScene(dir_ / "tex.png", png, kPng1x1);
  const fs::path path = dir_ / "textured.gltf";
  b.write(path);
  LoadOptions options;
  options.maxTextureSize = 16;
  const Scene scene = loadScene(path, options);
  ASSERT_GE(scene.images.size(), 1u);
  const Image& image = scene.images[0];
  ASSERT_EQ(image.width, 16);
  ASSERT_EQ(image.height, 8);
  bool warned = false;
  for (const std::string& warning : scene.warnings)
    warned = warned || contains(warning, "64 x 32 pixels; baked and previewed at 16 x 8");
  EXPECT_TRUE(warned);
  // Box filtering keeps each half's colour exactly; the checker's 2 x 2 becomes grey in the
  // first halving (4 x 4 source texels make the first output texel: 4 of them are the checker,
  // averaging 127.5, the other 12 red).
  const auto texel = [&](int x, int y, int c) {
    return image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4 + c];
  };
  EXPECT_EQ(texel(7, 4, 0), 255);
  EXPECT_EQ(texel(7, 4, 2), 0);
  EXPECT_EQ(texel(8, 4, 0), 0);
  EXPECT_EQ(texel(8, 4, 2), 255);
  EXPECT_NEAR(texel(0, 0, 0), (4 * 127.5 + 12 * 255) / 16, 1.0);
  EXPECT_NEAR(texel(0, 0, 1), 4 * 127.5 / 16, 1.0);
  // Exported files keep the original image.
  writeGltf(scene, dir_ / "exported.glb");
  const Scene again = loadScene(dir_ / "exported.glb");
  ASSERT_GE(again.images.size(), 1u);
  EXPECT_EQ(again.images[0].width, 64);
  EXPECT_EQ(again.images[0].height, 32);
}

TEST_F(MemoryBudgets, AnObjIsSizedFromItsFacesBeforeTheReaderRuns) {
  const fs::path path = dir_ / "many.obj";
  {
    std::ofstream obj(path);
    for (int i = 0; i < 3; ++i) obj << "v " << i % 2 << " " << i / 2 << " 0\n";
    for (int f = 0; f < 20000; ++f) obj << "f 1 2 3\n";
  }
  const std::string message = loadError(path, 2 * kMiB);
  EXPECT_TRUE(contains(message, "reading 20000 faces (60000 corners)")) << message;
  LoadOptions roomy;
  roomy.memoryLimit = 256 * kMiB;
  EXPECT_EQ(loadScene(path, roomy).triangleCount(), 20000u);
}

TEST_F(MemoryBudgets, ADensityWhoseChartsCannotFitIsRefusedBeforeUnwrapping) {
  GltfBuilder b = makeQuadScene();  // 1 m^2
  const fs::path path = dir_ / "quad.gltf";
  b.write(path);
  const Scene scene = loadScene(path);
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 1e7f;  // 10^14 texels
  PackOptions packOptions;
  packOptions.maxPages = 2;
  try {
    unwrapAndPack(scene, unwrapOptions, packOptions);
    FAIL() << "10^14 texels fit on 2 pages";
  } catch (const PagesExceededError& e) {
    std::cout << "[  message ] " << e.what() << "\n";
    EXPECT_TRUE(contains(e.what(), "cover at least")) << e.what();
    ASSERT_GT(e.texelsPerUnit, 0.0f);
    unwrapOptions.texelsPerUnit = e.texelsPerUnit;  // the density it names fits
    EXPECT_LE(unwrapAndPack(scene, unwrapOptions, packOptions).pages.size(), 2u);
  }
}

TEST_F(MemoryBudgets, RecordedPageSizesAreHeldToMaxSize) {
  PackOptions options;
  GltfBuilder b = makeQuadScene();
  b.json()["meshes"][0]["primitives"][0]["extras"] = {
      {"lightbake", {{"lightmapPage", 0}, {"lightmapPageSize", {65536, 65536}}}}};
  // TEXCOORD_1 for the quad: its TEXCOORD_0, which lies inside [0,1].
  b.json()["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] =
      b.json()["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"];
  const fs::path recorded = dir_ / "recorded.gltf";
  b.write(recorded);
  const Scene scene = loadScene(recorded);
  try {
    atlasFromLightmapUVs(scene, 16.0f, options);
    FAIL() << "a recorded page of 65536^2 was taken with maxSize " << options.maxSize;
  } catch (const Error& e) {
    std::cout << "[  message ] " << e.what() << "\n";
    EXPECT_TRUE(contains(e.what(), "records a size of 65536x65536")) << e.what();
    EXPECT_TRUE(contains(e.what(), "PackOptions::maxSize 2048")) << e.what();
  }
}

TEST_F(MemoryBudgets, ABakeThatCannotFitIsRefusedWithADensityThatDoes) {
  const fs::path path = dir_ / "quad.gltf";
  makeQuadScene().write(path);
  const Scene scene = loadScene(path);
  BakeOptions options;
  options.memoryLimit = residentBytes() + 64 * kMiB;
  options.supersample = 4;
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 4096.0f;
  const PackOptions packOptions;
  try {
    checkBakeFits(scene, unwrapOptions, packOptions, options);  // 16.8 M texels x 16 points
    FAIL() << "a bake of 2.7e8 sample points fit in 64 MiB";
  } catch (const Error& e) {
    std::cout << "[  message ] " << e.what() << "\n";
    const std::string text = e.what();
    const std::string key = "UnwrapOptions::texelsPerUnit ";
    ASSERT_TRUE(contains(text, key)) << text;
    unwrapOptions.texelsPerUnit = std::stof(text.substr(text.find(key) + key.size()));
    EXPECT_GT(unwrapOptions.texelsPerUnit, 0.0f);
    EXPECT_NO_THROW(checkBakeFits(scene, unwrapOptions, packOptions, options));
    // The bake itself at that density is not refused either (a bake of one sample, to keep it
    // short).
    options.samples = 1;
    EXPECT_NO_THROW(bake(scene, unwrapAndPack(scene, unwrapOptions, packOptions), options));
  }
}

TEST_F(MemoryBudgets, BakeChecksItsAtlasBeforeAllocating) {
  const fs::path path = dir_ / "quad.gltf";
  makeQuadScene().write(path);
  const Scene scene = loadScene(path);
  UnwrapOptions unwrapOptions;
  unwrapOptions.texelsPerUnit = 2000.0f;
  PackOptions packOptions;
  packOptions.maxSize = 4096;
  const Atlas atlas = unwrapAndPack(scene, unwrapOptions, packOptions);
  BakeOptions options;
  options.samples = 1;
  options.memoryLimit = residentBytes() + 16 * kMiB;  // the atlas holds 4 M texels
  try {
    bake(scene, atlas, options);
    FAIL() << "a bake of a 2048^2 page fit in 16 MiB";
  } catch (const Error& e) {
    std::cout << "[  message ] " << e.what() << "\n";
    EXPECT_TRUE(contains(e.what(), "baking 1 pages")) << e.what();
    EXPECT_TRUE(contains(e.what(), "BakeOptions::memoryLimit")) << e.what();
  }
}

}  // namespace
}  // namespace lightbake::test

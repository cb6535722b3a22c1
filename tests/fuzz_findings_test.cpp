// What the fuzz targets (fuzz/) found, one test per finding, each input built here; the inputs
// they found are replayed too (fuzz/regressions/, ctest fuzz_replay_* in the fuzz build).
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lightbake/io.h>
#include <lightbake/scene.h>
#include <stb_image_write.h>

#include "core/image.h"
#include "core/jpeg_check.h"
#include "load_error.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

namespace fs = std::filesystem;

// SOI, then a DHT segment: length, class/slot byte, the 16 code-length counts, the symbols.
std::vector<std::uint8_t> jpegWithHuffmanTable(const std::vector<int>& counts) {
  std::vector<std::uint8_t> bytes = {0xFF, 0xD8, 0xFF, 0xC4};
  int symbols = 0;
  for (int c : counts) symbols += c;
  const int length = 2 + 17 + symbols;
  bytes.push_back(static_cast<std::uint8_t>(length >> 8));
  bytes.push_back(static_cast<std::uint8_t>(length & 0xFF));
  bytes.push_back(0x00);  // DC table 0
  for (int c : counts) bytes.push_back(static_cast<std::uint8_t>(c));
  for (int i = 0; i < symbols; ++i) bytes.push_back(static_cast<std::uint8_t>(i));
  bytes.push_back(0xFF);
  bytes.push_back(0xD9);  // EOI
  return bytes;
}

// stb_image 2.27 writes past its Huffman arrays for a table of more than 256 symbols (found by
// fuzz_image: fuzz/regressions/image/jpeg_dht_*.jpg).
TEST(FuzzFindings, JpegHuffmanTableOfMoreThan256SymbolsIsRefusedBeforeStbImage) {
  const std::vector<std::uint8_t> over = jpegWithHuffmanTable(std::vector<int>(16, 20));  // 320
  Image image;
  std::string why;
  EXPECT_FALSE(decodeImage(over.data(), over.size(), image, why));
  EXPECT_EQ(why, "a JPEG Huffman table of 320 symbols (at most 256)");
  // The 9-byte input fuzz_image minimized: the counts run past the end of the file, where
  // stb_image reads zeros.
  const std::vector<std::uint8_t> found = {0xFF, 0xD8, 0xFF, 0xC4, 0x01, 0xA2, 0x01, 0xDF, 0x61};
  why.clear();
  EXPECT_FALSE(decodeImage(found.data(), found.size(), image, why));
  EXPECT_EQ(why, "a JPEG Huffman table of 320 symbols (at most 256)");
}

TEST(FuzzFindings, JpegHuffmanTablesUpTo256SymbolsPassTheCheck) {
  std::vector<int> counts(16, 16);  // exactly 256
  std::string why;
  const std::vector<std::uint8_t> full = jpegWithHuffmanTable(counts);
  EXPECT_TRUE(jpegHuffmanTablesFit(full.data(), full.size(), why)) << why;
  counts[15] = 17;  // 257
  const std::vector<std::uint8_t> over = jpegWithHuffmanTable(counts);
  EXPECT_FALSE(jpegHuffmanTablesFit(over.data(), over.size(), why));
  // Not a JPEG to stb_image (it does not start with 0xFF): not this check's business, and PNG's
  // compressed bytes may hold FF C4 anywhere.
  std::vector<std::uint8_t> png = solidPng(2, 2, {1, 2, 3, 255});
  png.insert(png.end(), over.begin() + 2, over.end());
  EXPECT_TRUE(jpegHuffmanTablesFit(png.data(), png.size(), why));
}

// A baseline JPEG as stb_image_write writes it (SOI, APP0, DQT, SOF0, DHT, SOS, data, EOI).
std::vector<std::uint8_t> writtenJpeg(int width, int height) {
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(width * height * 3));
  for (std::size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<std::uint8_t>(i * 37);
  std::vector<std::uint8_t> bytes;
  stbi_write_jpg_to_func(
      [](void* context, void* data, int size) {
        auto* out = static_cast<std::vector<std::uint8_t>*>(context);
        out->insert(out->end(), static_cast<std::uint8_t*>(data),
                    static_cast<std::uint8_t*>(data) + size);
      },
      &bytes, width, height, 3, pixels.data(), 90);
  return bytes;
}

std::size_t findMarker(const std::vector<std::uint8_t>& bytes, std::uint8_t marker) {
  for (std::size_t i = 0; i + 1 < bytes.size(); ++i)
    if (bytes[i] == 0xFF && bytes[i + 1] == marker) return i;
  return bytes.size();
}

// stb_image 2.27 decodes a scan with a Huffman table no DHT defined from uninitialised memory
// (found by fuzz_image: fuzz/regressions/image/jpeg_huff_decode_assert.jpg).
TEST(FuzzFindings, JpegScanWithAnUndefinedHuffmanTableIsRefusedBeforeStbImage) {
  const std::vector<std::uint8_t> good = writtenJpeg(19, 13);
  Image image;
  std::string why;
  ASSERT_TRUE(decodeImage(good.data(), good.size(), image, why)) << why;
  EXPECT_EQ(image.width, 19);
  const std::size_t scan = findMarker(good, 0xDA);
  ASSERT_LT(scan, good.size());
  // SOS: marker, length, component count, then per component its id and DC/AC table byte.
  std::vector<std::uint8_t> undefinedAc = good;
  undefinedAc[scan + 6] = 0x03;  // DC 0 (defined), AC 3 (never defined)
  EXPECT_FALSE(decodeImage(undefinedAc.data(), undefinedAc.size(), image, why));
  EXPECT_EQ(why, "a JPEG scan that uses a Huffman table no DHT segment defined (AC 3)");
  std::vector<std::uint8_t> undefinedDc = good;
  undefinedDc[scan + 8] = 0x21;  // the second component: DC 2
  EXPECT_FALSE(jpegHuffmanTablesFit(undefinedDc.data(), undefinedDc.size(), why));
  EXPECT_EQ(why, "a JPEG scan that uses a Huffman table no DHT segment defined (DC 2)");
  // The same scan after a DHT that defines the table passes: the segments are walked in order.
  const std::size_t dht = findMarker(good, 0xC4);
  ASSERT_LT(dht, scan);
  std::vector<std::uint8_t> defined = undefinedAc;
  const std::vector<std::uint8_t> acTable3 = {0xFF, 0xC4, 0x00, 0x14, 0x13, 1, 0, 0, 0, 0, 0,
                                              0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0x00};
  defined.insert(defined.begin() + static_cast<std::ptrdiff_t>(scan), acTable3.begin(),
                 acTable3.end());
  EXPECT_TRUE(jpegHuffmanTablesFit(defined.data(), defined.size(), why)) << why;
  // A table byte that names slot 3 inside an APP segment's payload defines nothing: stb_image
  // skips the payload by its length, and so does the walk.
  std::vector<std::uint8_t> hidden = undefinedAc;
  std::vector<std::uint8_t> app = {0xFF, 0xE1, 0x00,
                                   static_cast<std::uint8_t>(2 + acTable3.size())};
  app.insert(app.end(), acTable3.begin(), acTable3.end());
  hidden.insert(hidden.begin() + 2, app.begin(), app.end());
  EXPECT_FALSE(jpegHuffmanTablesFit(hidden.data(), hidden.size(), why));
}

// A TGA header and RLE data: type 10 (RLE true colour), 24 bits, `width` x `height`, then
// `packets` run-length packets of 128 pixels each.
std::vector<std::uint8_t> rleTga(int width, int height, int packets) {
  std::vector<std::uint8_t> bytes(18, 0);
  bytes[2] = 10;
  bytes[12] = static_cast<std::uint8_t>(width & 0xFF);
  bytes[13] = static_cast<std::uint8_t>(width >> 8);
  bytes[14] = static_cast<std::uint8_t>(height & 0xFF);
  bytes[15] = static_cast<std::uint8_t>(height >> 8);
  bytes[16] = 24;
  for (int p = 0; p < packets; ++p) bytes.insert(bytes.end(), {0xFF, 10, 20, 30});
  return bytes;
}

// stb_image reads zeros past a TGA's end: a 42-byte RLE file declaring 53 Mpixel decoded for 1 s
// into 270 MB (in the sanitizer build, past fuzz_image's timeout).
TEST(FuzzFindings, TgaWhoseRleDataCannotHoldItsPixelsIsRefused) {
  Image image;
  std::string why;
  // 16 x 16 = 256 pixels: two packets of 128 hold them.
  const std::vector<std::uint8_t> whole = rleTga(16, 16, 2);
  ASSERT_TRUE(decodeImage(whole.data(), whole.size(), image, why)) << why;
  EXPECT_EQ(image.width, 16);
  EXPECT_EQ(image.rgba[0], 30);  // TGA stores BGR
  const std::vector<std::uint8_t> short1 = rleTga(16, 16, 1);
  EXPECT_FALSE(decodeImage(short1.data(), short1.size(), image, why));
  EXPECT_EQ(why, "truncated TGA: 16 x 16 pixels need at least 26 bytes, the data has 22");
  const std::vector<std::uint8_t> huge = rleTga(65535, 810, 6);
  int width = 0, height = 0;
  EXPECT_FALSE(readImageSize(huge.data(), huge.size(), width, height, why));
  EXPECT_NE(why.find("truncated TGA: 65535 x 810 pixels"), std::string::npos) << why;
}

// stb_image's BMP reader returns an image of height 0 for a header that declares it; halving it
// for --max-texture-size divided by its empty pixel count (found by fuzz_image:
// fuzz/regressions/image/bmp_height_0.bmp).
TEST(FuzzFindings, ImageOfNoRowsIsRefused) {
  // BITMAPFILEHEADER (14 bytes) + BITMAPINFOHEADER (40): 4 x 0 pixels, 24 bits, uncompressed.
  std::vector<std::uint8_t> bmp(54 + 16, 0);
  auto put32 = [&](std::size_t at, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) bmp[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
  };
  bmp[0] = 'B';
  bmp[1] = 'M';
  put32(2, static_cast<std::uint32_t>(bmp.size()));
  put32(10, 54);
  put32(14, 40);
  put32(18, 4);  // width
  put32(22, 0);  // height
  bmp[26] = 1;   // planes
  bmp[28] = 24;  // bits per pixel
  Image image;
  std::string why;
  EXPECT_FALSE(decodeImage(bmp.data(), bmp.size(), image, why, 2));
  EXPECT_EQ(why, "an image of 4 x 0 pixels");
  int width = -1, height = -1;
  EXPECT_FALSE(readImageSize(bmp.data(), bmp.size(), width, height, why));
  EXPECT_EQ(why, "an image of 4 x 0 pixels");
  // A top-down BMP (negative height) is sized as the rows it decodes to, so that a 70-byte file
  // declaring 6 x 16777211 pixels is refused from its header (fuzz_image: a 14 s decode).
  put32(22, static_cast<std::uint32_t>(-16777211));
  ASSERT_TRUE(readImageSize(bmp.data(), bmp.size(), width, height, why)) << why;
  EXPECT_EQ(width, 4);
  EXPECT_EQ(height, 16777211);
}

// Through the glTF loader: a texture of such bytes is dropped with a warning naming the reason.
TEST(FuzzFindings, GltfTextureWithAnOversizedJpegHuffmanTableIsDroppedWithAWarning) {
  const fs::path dir = tempDir("fuzz_findings_jpeg");
  writeBytes(dir / "bad.jpg", jpegWithHuffmanTable(std::vector<int>(16, 20)));
  GltfBuilder b = makeQuadScene();
  const int image = b.addImage({{"uri", "bad.jpg"}});
  const int texture = b.addTexture({{"source", image}});
  setMaterialEverywhere(b,
                        {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", texture}}}}}});
  b.writeGltf(dir / "scene.gltf");
  const Scene scene = loadScene(dir / "scene.gltf");
  bool warned = false;
  for (const std::string& w : scene.warnings)
    warned |= w.find("a JPEG Huffman table of 320 symbols") != std::string::npos;
  EXPECT_TRUE(warned);
  fs::remove_all(dir);
}

// tinyobjloader converts a vertex weight's joint number to int unchecked: a number past int's
// range is refused by the pre-scan, naming the line (fuzz/regressions/obj/vw_joint_past_int.txt).
TEST(FuzzFindings, ObjVertexWeightPastIntIsRefused) {
  const fs::path dir = tempDir("fuzz_findings_vw");
  const fs::path path = dir / "weights.obj";
  writeBytes(path, {});
  {
    std::ofstream obj(path);
    obj << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvw 1 1.1e37 0.5\nf 1 2 3\n";
  }
  const std::string message = loadError(path);
  EXPECT_NE(message.find("line 4: vertex weight line (vw) holds 1.1e37"), std::string::npos)
      << message;
  {
    std::ofstream obj(path);
    obj << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvw 1 3 0.5\nf 1 2 3\n";  // in range: read as ever
  }
  EXPECT_EQ(loadScene(path).triangleCount(), 1u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lightbake::test

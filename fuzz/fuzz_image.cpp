// Textures: the bytes go to decodeTexture (src/io/import_internal.h), the one decode path of the
// glTF and OBJ loaders: sized from the header within the memory budget, then decodeImage
// (src/core/image.h), which hands PNG, JPEG, TGA, BMP and GIF to stb_image (the glTF loader lets
// only PNG and JPEG through; an OBJ's map_Kd may be any of them).
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lightbake::fuzz::expectOnlyErrors([&] { lightbake::fuzz::loadImageInput(data, size); });
  return 0;
}

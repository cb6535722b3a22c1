// Textures: the bytes go to decodeImage (src/core/image.h), the one decode path of the glTF and
// OBJ loaders, which hands PNG, JPEG and stb_image's other formats to stb_image (the glTF
// loader lets only PNG and JPEG through; an OBJ's map_Kd may be anything).
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lightbake::fuzz::expectOnlyErrors([&] { lightbake::fuzz::loadImageInput(data, size); });
  return 0;
}

// glTF JSON: the input is scene.gltf, beside buf.bin, tex.png and tex.jpg (fuzz_util.h), which
// it may name; buffers and images may also be data URIs inside it.
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lightbake::fuzz::expectOnlyErrors([&] { lightbake::fuzz::loadGltfInput(data, size); });
  return 0;
}

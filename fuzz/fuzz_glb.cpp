// GLB: the input is scene.glb (header, JSON chunk, BIN chunk), beside the fixed files of
// fuzz_util.h, which its JSON may name.
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lightbake::fuzz::expectOnlyErrors([&] { lightbake::fuzz::loadGlbInput(data, size); });
  return 0;
}

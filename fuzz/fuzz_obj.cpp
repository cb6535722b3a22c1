// OBJ + MTL: the input is scene.obj, then kMtlSeparator, then m.mtl (fuzz_util.h), so that both
// parsers are fuzzed; tex.png and tex.jpg lie beside for map_Kd.
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lightbake::fuzz::expectOnlyErrors([&] { lightbake::fuzz::loadObjInput(data, size); });
  return 0;
}

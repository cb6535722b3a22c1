// Radiance .hdr skies: the input is sky.hdr, read by loadEnvironmentMap.
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lightbake::fuzz::expectOnlyErrors([&] { lightbake::fuzz::loadHdrInput(data, size); });
  return 0;
}

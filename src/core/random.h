// Random numbers for the bake: a stream per texel sample, seeded by hashing, so that a texel's
// samples never depend on which thread draws them or in which order.
#pragma once

#include <cstdint>

#include <glm/vec2.hpp>

namespace lightbake {

// SplitMix64 finalizer: a good 64-bit hash of its input.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A stream of 64-bit draws: seeded by the seed (a hash already, as every caller's is) mixed with
// SplitMix64's hash of the stream number, drawn with wyrand
// (Wang Yi's generator, as in Go's runtime and Zig's standard library): the state walks an odd
// constant's multiples and each draw is one 64 x 64 -> 128-bit product folded to 64 bits. That
// is a third of SplitMix64's instructions per draw, and the draws still do not wait on each
// other (the state only adds). One 64-bit draw gives two 24-bit uniforms.
class Random {
 public:
  Random(std::uint64_t seed, std::uint64_t stream) : state_(seed ^ mix64(stream)) {}
  std::uint64_t next() {
    state_ += 0xA0761D6478BD642Full;
    const unsigned __int128 product =
        static_cast<unsigned __int128>(state_) * (state_ ^ 0xE7037ED1A0B428DBull);
    return static_cast<std::uint64_t>(product >> 64) ^ static_cast<std::uint64_t>(product);
  }
  // Uniform in [0, 1).
  float uniform() { return toUnit(next() >> 40); }
  // Two independent uniforms in [0, 1) from one draw.
  glm::vec2 uniform2() {
    const std::uint64_t draw = next();
    return glm::vec2(toUnit(draw >> 40), toUnit((draw >> 8) & 0xFFFFFFu));
  }

 private:
  // 24 bits to [0, 1), converted as a signed 32-bit integer: the same value, but one
  // instruction, where an unsigned 64-bit one takes a branch and a fix-up on x86-64.
  static float toUnit(std::uint64_t bits24) {
    return static_cast<float>(static_cast<std::int32_t>(bits24)) * (1.0f / 16777216.0f);
  }

  std::uint64_t state_;
};

}  // namespace lightbake

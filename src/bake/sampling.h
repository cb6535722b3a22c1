// Sampling functions of the bake: pure, small and each unit-tested (tests/sampling_test.cpp),
// as pbrt-v4 keeps util/sampling.h.
//
// This work follows:
// - Cigolle, Donow, Evangelakos, Mara, McGuire, Meyer 2014, "A Survey of Efficient
//   Representations for Independent Unit Vectors" (octahedral mapping);
// - Duff, Burgess, Christensen, Hery, Kensler, Liani, Villemin 2017, "Building an Orthonormal
//   Basis, Revisited" (the branchless basis around a normal);
// - Malley's method (Pharr, Jakob, Humphreys, "Physically Based Rendering", 3rd ed., 13.6.3): a
//   uniform point of the unit disk lifted onto the hemisphere is cosine-distributed;
// - Shirley and Chiu 1997, "A Low Distortion Map Between Disk and Square" (concentric map);
// - Vose 1991, "A Linear Algorithm for Generating Random Numbers with a Given Distribution"
//   (the alias table);
// - Veach and Guibas 1995, "Optimally Combining Sampling Techniques for Monte Carlo Rendering"
//   (multiple importance sampling, the balance heuristic).
//
// Inline: the wavefront's column loops call them per path vertex and must stay SIMD code.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "core/math.h"
#include "core/random.h"

namespace lightbake {

// pi / 4, the concentric map's angle per unit of its ratio of coordinates.
constexpr float kQuarterPiF = static_cast<float>(kPi / 4.0);

// ---- Unit vectors in 32 bits: octahedral mapping -------------------------------------------

// The scale of an octahedral component: the largest 16-bit signed integer, so that [-1, 1]
// uses the whole range. Decoded directions are within 1e-4 rad of the encoded ones.
constexpr float kOctahedralScale = 32767.0f;

// Unit `n` as two 16-bit signed components: the octahedron |x| + |y| + |z| = 1 projected onto
// z = 0, its lower half folded over the diagonals.
inline std::array<std::int16_t, 2> encodeOctahedral(const glm::vec3& n) {
  glm::vec2 p = glm::vec2(n) / (std::abs(n.x) + std::abs(n.y) + std::abs(n.z));
  if (n.z < 0)
    p = (1.0f - glm::abs(glm::vec2(p.y, p.x))) *
        glm::vec2(p.x >= 0 ? 1.0f : -1.0f, p.y >= 0 ? 1.0f : -1.0f);
  return {static_cast<std::int16_t>(std::lround(std::clamp(p.x, -1.0f, 1.0f) * kOctahedralScale)),
          static_cast<std::int16_t>(std::lround(std::clamp(p.y, -1.0f, 1.0f) * kOctahedralScale))};
}

// The direction of encodeOctahedral's two components `e`. Not unit: the caller normalizes what
// it interpolates.
inline glm::vec3 decodeOctahedral(const std::int16_t* e) {
  const float x = static_cast<float>(e[0]) * (1.0f / kOctahedralScale);
  const float y = static_cast<float>(e[1]) * (1.0f / kOctahedralScale);
  glm::vec3 n(x, y, 1.0f - std::abs(x) - std::abs(y));
  const float t = std::max(-n.z, 0.0f);
  n.x += n.x >= 0 ? -t : t;
  n.y += n.y >= 0 ? -t : t;
  return n;
}

// ---- Frames ---------------------------------------------------------------------------------

// A vector orthogonal to `n` (not unit), from the two components of n that are not the
// smallest where |n.x| is large.
inline glm::vec3 orthogonal(const glm::vec3& n) {
  return std::abs(n.x) > 0.5f ? glm::vec3(-n.y, n.x, 0.0f) : glm::vec3(0.0f, -n.z, n.y);
}

// Duff et al.'s orthonormal basis (t, s, n) around unit `n`: no normalization, no branch.
inline void basisAround(const glm::vec3& n, glm::vec3& t, glm::vec3& s) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z), b = n.x * n.y * a;
  t = glm::vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
  s = glm::vec3(b, sign + n.y * n.y * a, -n.y);
}

// ---- Disks ----------------------------------------------------------------------------------

// A uniform point of the unit disk from two uniforms in [0, 1): radius sqrt(u.x), angle
// 2 pi u.y (polar map).
inline glm::vec2 uniformDiskPolar(const glm::vec2& u) {
  const float r = std::sqrt(u.x), phi = kTwoPiF * u.y;
  return glm::vec2(r * std::cos(phi), r * std::sin(phi));
}

// The point (su, sv) of the unit square mapped onto the unit disk: (x, y), and r2 = its squared
// radius. Shirley and Chiu's concentric map, which keeps areas (a uniform point of the square
// gives a uniform point of the disk) and needs one draw, where rejection from the square takes
// 1.27 and a branch the processor cannot predict. Its angle's sine and cosine are Taylor
// polynomials (within 3e-7 on [-pi/4, pi/4]) and its cases are selects, so that a loop of it
// is SIMD code.
inline void concentricDiskPoint(float su, float sv, float& x, float& y, float& r2) {
  const float a = 2.0f * su - 1.0f, b = 2.0f * sv - 1.0f;
  // The larger of |a|, |b| is the radius; the other over it, times pi/4, the angle from the
  // nearer axis. Selects as arithmetic on 0 or 1: GCC's vectorizer takes these, not ?: on
  // floats.
  const float wide = static_cast<float>(std::abs(a) > std::abs(b));
  const float r = b + wide * (a - b), other = a + wide * (b - a);
  // |other| <= |r|, so at r = 0 it is 0 too, and so is t.
  const float t = other / (r + static_cast<float>(r == 0.0f));
  const float theta = kQuarterPiF * t, theta2 = theta * theta;
  const float sine =
      theta * (1.0f + theta2 * (-1.0f / 6 + theta2 * (1.0f / 120 + theta2 * (-1.0f / 5040))));
  const float cosine =
      1.0f +
      theta2 * (-0.5f + theta2 * (1.0f / 24 + theta2 * (-1.0f / 720 + theta2 * (1.0f / 40320))));
  x = r * (sine + wide * (cosine - sine));
  y = r * (cosine + wide * (sine - cosine));
  r2 = r * r;
}

// ---- Hemispheres ----------------------------------------------------------------------------

// The disk point (x, y), r2 = x^2 + y^2, lifted onto the hemisphere around unit normal
// (nx, ny, nz) in Duff et al.'s basis: the direction (wx, wy, wz). For a uniform disk point the
// direction is cosine-distributed (Malley's method). Components, not vectors: a loop of it over
// columns is SIMD code.
inline void liftDiskPoint(float nx, float ny, float nz, float x, float y, float r2, float& wx,
                          float& wy, float& wz) {
  const float sign = std::copysign(1.0f, nz);
  const float a = -1.0f / (sign + nz), b = nx * ny * a;
  const float up = std::sqrt(std::max(0.0f, 1.0f - r2));
  // t = (1 + sign nx^2 a, sign b, -sign nx), s = (b, sign + ny^2 a, -ny); w = t x + s y + n up
  wx = (1.0f + sign * nx * nx * a) * x + b * y + nx * up;
  wy = sign * b * x + (sign + ny * ny * a) * y + ny * up;
  wz = -sign * nx * x - ny * y + nz * up;
}

// A cosine-distributed direction around unit `n` (density cos(theta) / pi per steradian):
// Malley's method with the disk point drawn by rejection from the square (1.27 tries on
// average), cheaper than a sine and a cosine where the draws are not in a column loop.
inline glm::vec3 cosineDirection(const glm::vec3& n, Random& rng) {
  float x, y, r2;
  do {
    const glm::vec2 u = rng.uniform2();
    x = 2.0f * u.x - 1.0f;
    y = 2.0f * u.y - 1.0f;
    r2 = x * x + y * y;
  } while (r2 >= 1.0f);
  glm::vec3 t, s;
  basisAround(n, t, s);
  return t * x + s * y + n * std::sqrt(1.0f - r2);
}

// Density per steradian of cosineDirection (and of a lifted uniform disk point) at the
// direction whose cosine with the normal is `cosine`.
inline float cosineHemispherePdf(float cosine) {
  return cosine * kInvPiF;
}

// ---- Triangles ------------------------------------------------------------------------------

// Two uniforms in [0, 1) made the barycentrics (of corners 1 and 2) of a uniform point of a
// triangle: the half of the square beyond the diagonal folded back onto the other, without a
// branch (it goes either way half the time).
inline void foldIntoTriangle(float& b1, float& b2) {
  const float fold = b1 + b2 > 1.0f ? 1.0f : 0.0f;
  b1 += fold * (1.0f - 2.0f * b1);
  b2 += fold * (1.0f - 2.0f * b2);
}

// ---- Discrete distributions: Vose's alias table ---------------------------------------------

// Draws index i with probability weights[i] / sum of the weights, in constant time from one
// uniform: column floor(u n) of the table, then that column's own index where the fraction of
// u n is under its threshold, else its alias.
class AliasTable {
 public:
  AliasTable() = default;
  // Weights not negative, with a positive sum (or none at all).
  explicit AliasTable(const std::vector<double>& weights) {
    const std::size_t n = weights.size();
    alias_.resize(n);
    threshold_.resize(n);
    double total = 0.0;
    for (double w : weights) total += w;
    std::vector<double> scaled(n);
    std::vector<std::size_t> small, large;
    for (std::size_t i = 0; i < n; ++i) {
      scaled[i] = weights[i] / total * static_cast<double>(n);
      (scaled[i] < 1.0 ? small : large).push_back(i);
    }
    while (!small.empty() && !large.empty()) {
      const std::size_t s = small.back(), l = large.back();
      small.pop_back();
      threshold_[s] = static_cast<float>(scaled[s]);
      alias_[s] = static_cast<std::uint32_t>(l);
      scaled[l] -= 1.0 - scaled[s];
      if (scaled[l] < 1.0) {
        large.pop_back();
        small.push_back(l);
      }
    }
    // What is left is 1 up to rounding: its own index always.
    for (std::size_t i : large) threshold_[i] = 1.0f, alias_[i] = static_cast<std::uint32_t>(i);
    for (std::size_t i : small) threshold_[i] = 1.0f, alias_[i] = static_cast<std::uint32_t>(i);
  }

  std::size_t size() const { return threshold_.size(); }

  // The index drawn by uniform u in [0, 1). Not for an empty table.
  std::uint32_t pick(float u) const {
    const float scaled = u * static_cast<float>(threshold_.size());
    const std::size_t i = std::min(threshold_.size() - 1, static_cast<std::size_t>(scaled));
    const float fraction = scaled - static_cast<float>(i);
    return fraction < threshold_[i] ? static_cast<std::uint32_t>(i) : alias_[i];
  }

 private:
  std::vector<float> threshold_;
  std::vector<std::uint32_t> alias_;
};

// ---- Multiple importance sampling -----------------------------------------------------------

// Veach's balance heuristic: the weight of a sample drawn with density `pdf` where another
// technique could have drawn it with density `otherPdf` (both per the same measure). The two
// weights of a sample add up to 1.
inline float balanceHeuristic(float pdf, float otherPdf) {
  return pdf / (pdf + otherPdf);
}

}  // namespace lightbake

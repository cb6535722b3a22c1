// Reading a directional light map (BakeOptions::directional, `--directional sh`): the flat light
// map F (E/pi for the surface's own normal N) and, per texel, r = M1 / M0 of the luminance of
// the incoming radiance (LightmapPage::directional; the SH L1 over L0, L1_m / L0 = sqrt(3) r_m),
// give E/pi for another normal n (a normal map's) as
//
//   E/pi(n) = F x g(n) / g(N),   g(n) = a + (1 - a) (p + 1) q^p,
//   rho = min(|r|, 1),  q = (1 + n . r / |r|) / 2,  p = 1 + 2 rho,  a = (1 - rho) / (1 + rho),
//
// g being the Geomerics irradiance reconstruction from L1 SH (R0 = L0, R1 = L1 / 2 in its
// terms, so |R1| / R0 = |r|; Iwanicki and Sloan, "Precomputed Lighting in Call of Duty:
// Infinite Warfare", 2017, and the CEDEC 2015 Geomerics notes), which never goes negative: the
// non-negative L1 fix is the clamp of rho to 1, past which a would turn negative. Dividing by
// g(N) keeps the flat light map as it is where the normal map leaves the normal alone: a
// surface without bumps shows its flat bake to the byte.
//
// For light from one direction l (a delta light): |r| = 1, g(n) = 4 ((1 + n . l) / 2)^3, and
// E/pi(n) = F ((1 + n . l) / (1 + N . l))^3; with l = N, cos^3-like ((1 + cos t) / 2)^3 for n
// tilted by t from N: exact at t = 0, 0.812 at 30 degrees (cosine law 0.866), 0.422 at 60 (0.5).
// A uniform sky over the hemisphere gives r = N / 2 (rho 1/2).
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace lightbake {

// g(n) above, for unit n.
inline float directionalShape(const glm::vec3& r, const glm::vec3& n) {
  const float length = glm::length(r);
  if (!(length > 1e-6f)) return 1.0f;  // no direction: a = 1, g = 1
  const float rho = std::min(length, 1.0f);
  const float q = std::clamp(0.5f * (1.0f + glm::dot(n, r) / length), 0.0f, 1.0f);
  const float p = 1.0f + 2.0f * rho;
  const float a = (1.0f - rho) / (1.0f + rho);
  return a + (1.0f - a) * (p + 1.0f) * std::pow(q, p);
}

// g(n) / g(N): what the flat light map's E/pi is multiplied by for normal n (unit) on a surface
// of normal N (unit, the one baked: the interpolated vertex normal).
inline float directionalScale(const glm::vec3& r, const glm::vec3& surfaceNormal,
                              const glm::vec3& n) {
  return directionalShape(r, n) / std::max(directionalShape(r, surfaceNormal), 1e-4f);
}

// A directional PNG texel (RGB bytes, encodeLightmapPng's linear encoding of (r + 1) / 2) back
// to r.
inline glm::vec3 decodeDirectionalTexel(float red, float green, float blue) {
  return glm::vec3(red, green, blue) * (2.0f / 255.0f) - 1.0f;
}

}  // namespace lightbake

// How a triangle's map from 3D to UV distorts it: the singular values of its Jacobian, those of
// the stretch metric of Sander, Snyder, Gortler and Hoppe ("Texture Mapping Progressive Meshes",
// 2001), here of the map from the surface to the texture. Unwrap and pack's measurements judge
// charts by them.
//
// Contract: triangleDistortion takes the three corners in metres and their UVs in texels (any UV
// unit gives the singular values in that unit per metre); a triangle without area in 3D gives
// zeros. Pure, never throws.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace lightbake {

struct Distortion {
  // UV units (texels) per metre along the most and the least stretched directions.
  double sigmaMax = 0.0, sigmaMin = 0.0;
  // Texels per metre on average: sqrt(UV area / 3D area).
  double density() const { return std::sqrt(sigmaMax * sigmaMin); }
  // Anisotropy, 1 for a similarity; infinite where the UVs fold the triangle to a line.
  double stretch() const { return sigmaMin > 0 ? sigmaMax / sigmaMin : INFINITY; }
};

inline Distortion triangleDistortion(const glm::dvec3 p[3], const glm::dvec2 uv[3]) {
  const glm::dvec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
  const double len1 = glm::length(e1);
  const glm::dvec3 n = glm::cross(e1, e2);
  const double twiceArea = glm::length(n);
  if (!(len1 > 0) || !(twiceArea > 0)) return {};
  const glm::dvec3 x = e1 / len1, y = glm::cross(n / twiceArea, x);
  // Local 2D frame: q1 = (len1, 0), q2 = (e2.x, e2.y).
  const double q2x = glm::dot(e2, x), q2y = glm::dot(e2, y);
  const glm::dvec2 d1 = uv[1] - uv[0], d2 = uv[2] - uv[0];
  // J = [d1 d2] * inverse([[len1, q2x], [0, q2y]])
  const double a = d1.x / len1, c = d1.y / len1;
  const double b = (d2.x - a * q2x) / q2y, d = (d2.y - c * q2x) / q2y;
  // Singular values of [[a, b], [c, d]].
  const double s1 = a * a + b * b + c * c + d * d;
  const double det = std::abs(a * d - b * c);
  const double root = std::sqrt(std::max(0.0, s1 * s1 - 4.0 * det * det));
  Distortion out;
  out.sigmaMax = std::sqrt(std::max(0.0, (s1 + root) / 2.0));
  out.sigmaMin = out.sigmaMax > 0 ? det / out.sigmaMax : 0.0;
  return out;
}

}  // namespace lightbake

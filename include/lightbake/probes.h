// Light probes (`bake --probes`): at points in the empty space of a scene, the incoming radiance
// as real spherical harmonics up to L2 (9 coefficients per RGB channel), so that an object that
// moves through the scene is lit by the baked light of where it stands.
//
// - Placement: a regular grid over the scene's bounds (Auto: the spacing chosen from the scene's
//   size, at most ProbeOptions::maxAutoProbes probes; Grid: a given spacing), or the user's own
//   points. A grid's probes sit at cell centres: n = max(1, floor(extent / spacing)) per axis,
//   the lattice centred in the bounds.
// - Validity: a probe is invalid (left out, never moved) when more than backfaceLimit of its rays
//   hit the back of a single-sided face (it is inside or under geometry), or when its nearest
//   hit over all its rays is closer than the minimum distance (on or in a surface).
// - Coefficients: Monte Carlo over uniform directions of the sphere, each ray's radiance from the
//   bake's own integrator (integrator.h): the sky where it escapes; where it hits a surface, the
//   surface's emission plus its albedo times E/pi there, from one path started at the hit as a
//   texel's path is. Lights seen straight from the probe are added exactly (one shadow ray each;
//   lights with a size at their centre). Sample s of probe i draws from streams seeded from
//   (seed, i, s): the result does not depend on the thread count.
// - SH convention (also written into probes.json): real orthonormal SH in world coordinates
//   (glTF: +Y up), index k = l (l + 1) + m, Y00 = 0.282095, Y1-1 = 0.488603 y, Y10 = 0.488603 z,
//   Y11 = 0.488603 x, Y2-2 = 1.092548 xy, Y2-1 = 1.092548 yz, Y20 = 0.315392 (3z^2 - 1),
//   Y21 = 1.092548 xz, Y22 = 0.546274 (x^2 - y^2); coefficients L_k = integral of L(w) Y_k(w) dw
//   of radiance (linear RGB, W sr^-1 m^-2 as the light map's units). Irradiance for normal n:
//   E(n) = sum_k A_l L_k Y_k(n) with A0 = pi, A1 = 2 pi / 3, A2 = pi / 4 (Ramamoorthi and
//   Hanrahan 2001).
// - Interpolation (interpolateProbes): trilinear over the grid's cell around the point, invalid
//   corners left out and the weights of the rest renormalized; where all eight are invalid, or
//   for a set of user points (no grid), the nearest valid probe.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/bake.h>
#include <lightbake/scene.h>

namespace lightbake {

enum class ProbePlacement { Auto, Grid, Points };

struct ProbeOptions {
  ProbePlacement placement = ProbePlacement::Auto;
  float spacing = 0.0f;           // Grid: metres between probes (> 0)
  std::vector<glm::vec3> points;  // Points: the user's probes
  // Auto: the smallest spacing (growing by 10% steps from cbrt(volume / this)) that keeps the
  // grid at or under this many probes.
  int maxAutoProbes = 2048;
  // The most probes a grid may have: more is an OptionsError (a spacing too small).
  int maxProbes = 1000000;
  int samples = 1024;  // rays (and paths) per probe, at least 16
  // Invalid above this share of rays seeing the back of a single-sided face.
  float backfaceLimit = 0.1f;
  // Invalid when a surface is closer than this (metres); negative: a tenth of the grid's
  // spacing, or for user points 0.1% of the scene's bounding-box diagonal.
  float minDistance = -1.0f;
};

using ShCoefficients = std::array<glm::vec3, 9>;  // RGB per basis function, k = l (l + 1) + m

struct Probe {
  glm::vec3 position{0.0f};
  bool valid = true;
  ShCoefficients sh{};            // radiance coefficients; zero for an invalid probe
  float backfaceFraction = 0.0f;  // of its rays
  float nearestSurface = 0.0f;    // metres; infinity when every ray escaped
};

struct ProbeSet {
  ProbePlacement placement = ProbePlacement::Auto;
  std::vector<Probe> probes;  // a grid's in x-fastest order: i + nx (j + ny k)
  glm::ivec3 counts{0};       // grid probes per axis; 0 for user points
  glm::vec3 origin{0.0f};     // the grid's first probe
  float spacing = 0.0f;       // grid spacing (metres); 0 for user points
  float minDistance = 0.0f;   // the distance used (ProbeOptions::minDistance resolved)
  int samples = 0;
  std::size_t invalid = 0;
  double seconds = 0.0;
  std::uint64_t rays = 0;  // every ray traced, paths' and shadow rays included
};

// Places and bakes the probes with the bake's integrator and options (samples per probe from
// `options`; bakeOptions gives the sky, bounces, light overrides, seed and threads). Throws
// OptionsError naming the ProbeOptions field for options that cannot work.
ProbeSet bakeProbes(const Scene& scene, const ProbeOptions& options,
                    const BakeOptions& bakeOptions);

// The probe positions `options` asks for, without baking: (positions, counts, origin, spacing)
// of the ProbeSet bakeProbes makes.
ProbeSet placeProbes(const Scene& scene, const ProbeOptions& options);

// A probe points file: {"points": [[x, y, z], ...]} or a bare array of [x, y, z]. Throws Error
// naming the file and the problem.
std::vector<glm::vec3> readProbePoints(const std::filesystem::path& path);

// The 9 basis functions at unit direction w (the convention above).
std::array<float, 9> shBasis(const glm::vec3& w);
// Irradiance over pi for unit normal n from radiance coefficients (the light map's quantity):
// E(n) / pi, with the cosine-lobe constants above; clamped at 0.
glm::vec3 shIrradianceOverPi(const ShCoefficients& sh, const glm::vec3& n);
// Radiance coefficients at `point`, interpolated as above; zero when no probe is valid.
ShCoefficients interpolateProbes(const ProbeSet& set, const glm::vec3& point);

// probes.json: the convention, the placement, and per probe its position, validity and
// coefficients. Deterministic (no times).
std::string probesJson(const ProbeSet& set);
// Reads probes.json back (for `lightbake render --probe-test`). Throws Error naming the file.
ProbeSet readProbesJson(const std::filesystem::path& path);

}  // namespace lightbake

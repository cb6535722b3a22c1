// The bake's sampling functions (src/bake/sampling.h, sky_sampler.h) against known answers, as
// pbrt-v4's util/sampling_test.cpp checks its own: densities integrate to 1, a mapping's samples
// have the moments they should, the alias table draws each index with its weight, and inverse
// mappings round-trip. Monte Carlo checks use N draws and tolerances of at least 4 standard
// errors (sigma / sqrt(N)), so that they fail only when the answer is wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "bake/sampling.h"
#include "bake/sky_sampler.h"
#include "core/random.h"

namespace lightbake::test {
namespace {

constexpr int kDraws = 200000;  // standard error of a mean of a unit-variance quantity: 0.0022

// A quasi-random point of the unit square: the 2D Halton sequence (bases 2 and 3), so that
// quadrature over the square converges faster than random draws.
glm::vec2 halton(int i) {
  auto radicalInverse = [](int n, int base) {
    double value = 0.0, scale = 1.0 / base;
    for (; n > 0; n /= base, scale /= base) value += (n % base) * scale;
    return static_cast<float>(value);
  };
  return glm::vec2(radicalInverse(i + 1, 2), radicalInverse(i + 1, 3));
}

TEST(Sampling, OctahedralRoundTripsWithinTheStatedError) {
  Random rng(1, 2);
  double worst = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    // Uniform directions on the sphere, every octant and the folded lower half included.
    const glm::vec2 u = rng.uniform2();
    const float z = 1.0f - 2.0f * u.x, r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const glm::vec3 n(r * std::cos(kTwoPiF * u.y), r * std::sin(kTwoPiF * u.y), z);
    const auto e = encodeOctahedral(n);
    const glm::vec3 back = glm::normalize(decodeOctahedral(e.data()));
    // The angle from its sine, in double: acos of a float cosine near 1 is off by 3e-4.
    const double sine = glm::length(glm::cross(glm::dvec3(back), glm::dvec3(n)));
    worst = std::max(worst, std::asin(std::min(1.0, sine)));
  }
  EXPECT_LT(worst, 1e-4);  // radians
  // The poles and the axes exactly.
  for (const glm::vec3 axis :
       {glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::vec3(1, 0, 0), glm::vec3(0, -1, 0)}) {
    const auto e = encodeOctahedral(axis);
    EXPECT_EQ(glm::normalize(decodeOctahedral(e.data())), axis);
  }
}

TEST(Sampling, BasisAroundANormalIsOrthonormal) {
  Random rng(3, 4);
  for (int i = 0; i < 10000; ++i) {
    const glm::vec2 u = rng.uniform2();
    const float z = 1.0f - 2.0f * u.x, r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const glm::vec3 n(r * std::cos(kTwoPiF * u.y), r * std::sin(kTwoPiF * u.y), z);
    glm::vec3 t, s;
    basisAround(n, t, s);
    EXPECT_NEAR(glm::length(t), 1.0f, 1e-5f);
    EXPECT_NEAR(glm::length(s), 1.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(t, s), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(t, n), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(s, n), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(orthogonal(n), n), 0.0f, 1e-6f);
    EXPECT_GE(glm::length(orthogonal(n)), 0.5f);  // never near zero: n's two largest components
  }
}

// A uniform point of the unit disk: E[x] = E[y] = 0, E[x^2] = E[y^2] = 1/4, E[r^2] = 1/2, and a
// quarter of the points within radius 1/2.
template <typename Draw>
void expectUniformOnTheDisk(Draw draw) {
  double x = 0, y = 0, xx = 0, yy = 0, xy = 0, rr = 0;
  int inner = 0;
  for (int i = 0; i < kDraws; ++i) {
    const glm::vec3 p = draw(i);  // x, y, r^2
    ASSERT_LE(p.z, 1.0f + 1e-6f);
    EXPECT_NEAR(p.z, p.x * p.x + p.y * p.y, 1e-5f);
    x += p.x, y += p.y, xx += p.x * p.x, yy += p.y * p.y, xy += p.x * p.y, rr += p.z;
    inner += p.z < 0.25f ? 1 : 0;
  }
  const double n = kDraws;
  EXPECT_NEAR(x / n, 0.0, 0.005);  // sigma of x: 1/2
  EXPECT_NEAR(y / n, 0.0, 0.005);
  EXPECT_NEAR(xx / n, 0.25, 0.003);
  EXPECT_NEAR(yy / n, 0.25, 0.003);
  EXPECT_NEAR(xy / n, 0.0, 0.003);
  EXPECT_NEAR(rr / n, 0.5, 0.003);
  EXPECT_NEAR(inner / n, 0.25, 0.004);
}

TEST(Sampling, PolarDiskPointsAreUniform) {
  Random rng(5, 6);
  expectUniformOnTheDisk([&](int) {
    const glm::vec2 p = uniformDiskPolar(rng.uniform2());
    return glm::vec3(p, p.x * p.x + p.y * p.y);
  });
}

TEST(Sampling, ConcentricDiskPointsAreUniform) {
  Random rng(7, 8);
  expectUniformOnTheDisk([&](int) {
    const glm::vec2 u = rng.uniform2();
    glm::vec3 p;
    concentricDiskPoint(u.x, u.y, p.x, p.y, p.z);
    return p;
  });
}

// The concentric map is Shirley and Chiu's: its polynomial sine and cosine agree with the
// exact map within the stated 3e-7 (times the radius), corners and centre included.
TEST(Sampling, ConcentricDiskMatchesTheExactMap) {
  auto exact = [](float su, float sv) {
    const double a = 2.0 * su - 1.0, b = 2.0 * sv - 1.0;
    if (a == 0 && b == 0) return glm::dvec2(0.0);
    const double r = std::abs(a) > std::abs(b) ? a : b;
    const double theta =
        std::abs(a) > std::abs(b) ? kPi / 4 * (b / a) : kPi / 2 - kPi / 4 * (a / b);
    return glm::dvec2(r * std::cos(theta), r * std::sin(theta));
  };
  for (int i = 0; i <= 64; ++i)
    for (int j = 0; j <= 64; ++j) {
      const float su = i / 64.0f, sv = j / 64.0f;
      float x, y, r2;
      concentricDiskPoint(su, sv, x, y, r2);
      const glm::dvec2 e = exact(su, sv);
      EXPECT_NEAR(x, e.x, 1e-6) << su << ", " << sv;
      EXPECT_NEAR(y, e.y, 1e-6) << su << ", " << sv;
    }
}

// Cosine-distributed directions (density cos / pi): E[cos] = 2/3, E[cos^2] = 1/2, the
// tangential components average to 0, every direction is unit and above the surface.
template <typename Draw>
void expectCosineDistributed(const glm::vec3& n, Draw draw) {
  double c = 0, cc = 0;
  glm::dvec3 mean(0.0);
  for (int i = 0; i < kDraws; ++i) {
    const glm::vec3 w = draw(i);
    ASSERT_NEAR(glm::length(w), 1.0f, 1e-5f);
    const double cosine = glm::dot(w, n);
    ASSERT_GE(cosine, -1e-6);
    c += cosine, cc += cosine * cosine;
    mean += glm::dvec3(w);
  }
  const double count = kDraws;
  EXPECT_NEAR(c / count, 2.0 / 3.0, 0.002);  // sigma of cos: 0.24
  EXPECT_NEAR(cc / count, 0.5, 0.002);
  const glm::dvec3 tangential = mean / count - glm::dvec3(n) * (c / count);
  EXPECT_NEAR(glm::length(tangential), 0.0, 0.006);
}

TEST(Sampling, CosineDirectionsAreCosineDistributed) {
  for (const glm::vec3 n :
       {glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::normalize(glm::vec3(0.3f, -0.8f, 0.2f))}) {
    Random rng(9, 10);
    expectCosineDistributed(n, [&](int) { return cosineDirection(n, rng); });
  }
}

// The wavefront's bounce: a concentric disk point lifted onto the hemisphere.
TEST(Sampling, LiftedConcentricDiskPointsAreCosineDistributed) {
  for (const glm::vec3 n : {glm::vec3(0, 1, 0), glm::normalize(glm::vec3(-0.5f, 0.1f, -0.7f))}) {
    Random rng(11, 12);
    expectCosineDistributed(n, [&](int) {
      const glm::vec2 u = rng.uniform2();
      float x, y, r2;
      concentricDiskPoint(u.x, u.y, x, y, r2);
      glm::vec3 w;
      liftDiskPoint(n.x, n.y, n.z, x, y, r2, w.x, w.y, w.z);
      return w;
    });
  }
}

// cos / pi integrates to 1 over the hemisphere (quadrature in theta, phi).
TEST(Sampling, CosineHemispherePdfIntegratesToOne) {
  const int steps = 512;
  double sum = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double theta = (i + 0.5) * (kPi / 2) / steps;
    // d(omega) = sin(theta) dtheta dphi; phi integrates to 2 pi.
    sum += cosineHemispherePdf(static_cast<float>(std::cos(theta))) * std::sin(theta) *
           (kPi / 2 / steps) * kTwoPi;
  }
  EXPECT_NEAR(sum, 1.0, 1e-5);
}

// Folded square points are uniform on the triangle: barycentrics in it, each averaging 1/3,
// and a quarter of the points in each of the four half-size triangles.
TEST(Sampling, FoldedPointsAreUniformOnTheTriangle) {
  Random rng(13, 14);
  double m1 = 0, m2 = 0;
  int corner0 = 0, corner1 = 0, corner2 = 0, middle = 0;
  for (int i = 0; i < kDraws; ++i) {
    glm::vec2 u = rng.uniform2();
    foldIntoTriangle(u.x, u.y);
    ASSERT_GE(u.x, 0.0f);
    ASSERT_GE(u.y, 0.0f);
    ASSERT_LE(u.x + u.y, 1.0f + 1e-6f);
    m1 += u.x, m2 += u.y;
    if (u.x + u.y < 0.5f)
      ++corner0;
    else if (u.x > 0.5f)
      ++corner1;
    else if (u.y > 0.5f)
      ++corner2;
    else
      ++middle;
  }
  const double n = kDraws;
  EXPECT_NEAR(m1 / n, 1.0 / 3.0, 0.003);  // sigma of a barycentric: 0.24
  EXPECT_NEAR(m2 / n, 1.0 / 3.0, 0.003);
  for (int count : {corner0, corner1, corner2, middle}) EXPECT_NEAR(count / n, 0.25, 0.004);
}

// Each index is drawn with its weight's share, zero weights never; with quasi-random uniforms
// the shares are within a fraction of a percent.
TEST(Sampling, AliasTableDrawsEachIndexWithItsWeight) {
  const std::vector<double> weights{1.0, 0.0, 7.5, 0.25, 3.0, 3.0, 0.001, 12.0};
  double total = 0.0;
  for (double w : weights) total += w;
  const AliasTable table(weights);
  ASSERT_EQ(table.size(), weights.size());
  std::vector<int> counts(weights.size(), 0);
  for (int i = 0; i < kDraws; ++i) {
    const std::uint32_t k = table.pick(halton(i).x);
    ASSERT_LT(k, weights.size());
    ++counts[k];
  }
  for (std::size_t k = 0; k < weights.size(); ++k)
    EXPECT_NEAR(counts[k] / static_cast<double>(kDraws), weights[k] / total, 2e-4) << "index " << k;
  EXPECT_EQ(counts[1], 0);
  // One entry: always drawn, also at the ends of [0, 1).
  const AliasTable one(std::vector<double>{5.0});
  EXPECT_EQ(one.pick(0.0f), 0u);
  EXPECT_EQ(one.pick(0.999999f), 0u);
}

TEST(Sampling, BalanceHeuristicWeightsAddUpToOne) {
  for (const auto& [a, b] : {std::pair{1.0f, 1.0f}, std::pair{0.2f, 5.0f}, std::pair{3.0f, 0.0f},
                             std::pair{1e-6f, 1e6f}}) {
    EXPECT_NEAR(balanceHeuristic(a, b) + balanceHeuristic(b, a), 1.0f, 1e-6f);
    EXPECT_GE(balanceHeuristic(a, b), 0.0f);
  }
  EXPECT_EQ(balanceHeuristic(1.0f, 1.0f), 0.5f);
  EXPECT_EQ(balanceHeuristic(2.0f, 0.0f), 1.0f);
}

// An equirectangular sky of uneven pixels: the density of its directions integrates to 1 over
// the sphere, sample() gives the density pdf() gives at its direction, and the directions fall
// in each pixel in proportion to its luminance x solid angle.
TEST(Sampling, SkySamplerDensityIntegratesToOneAndMatchesItsDraws) {
  EnvironmentMap map;
  map.width = 8;
  map.height = 4;
  for (int i = 0; i < map.width * map.height; ++i)
    map.radiance.push_back(glm::vec3(0.5f + static_cast<float>((i * 7) % 5), 1.0f, 0.2f));
  map.radiance[3] = glm::vec3(0.0f);  // a black pixel is never drawn
  const SkySampler sky(map);
  ASSERT_FALSE(sky.empty());
  // Integral of pdf over the sphere: midpoint quadrature in (theta, phi) on a grid finer than
  // the pixels, where pdf x sin(theta) is constant per pixel.
  const int rows = 64, columns = 128;
  double integral = 0.0;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < columns; ++j) {
      const double theta = (i + 0.5) * kPi / rows, phi = (j + 0.5) * kTwoPi / columns - kPi;
      const glm::vec3 d(static_cast<float>(std::sin(theta) * std::sin(phi)),
                        static_cast<float>(std::cos(theta)),
                        static_cast<float>(-std::sin(theta) * std::cos(phi)));
      integral += sky.pdf(d) * std::sin(theta) * (kPi / rows) * (kTwoPi / columns);
    }
  EXPECT_NEAR(integral, 1.0, 1e-3);
  Random rng(15, 16);
  int disagreements = 0;
  std::vector<int> perPixel(map.radiance.size(), 0);
  for (int i = 0; i < kDraws; ++i) {
    const glm::vec2 u = rng.uniform2();
    float pdf = 0.0f;
    const glm::vec3 d = sky.sample(u.x, u.y, pdf);
    ASSERT_NEAR(glm::length(d), 1.0f, 1e-5f);
    // pdf() recomputes the angles from the float direction: near a pole or a pixel's border
    // that rounding moves it, elsewhere the two agree.
    if (std::abs(pdf - sky.pdf(d)) > 1e-3f * pdf) ++disagreements;
    const double column = (0.5 + std::atan2(d.x, -d.z) / kTwoPi) * map.width;
    const double row =
        std::acos(std::clamp(static_cast<double>(d.y), -1.0, 1.0)) / kPi * map.height;
    ++perPixel[static_cast<std::size_t>(std::clamp(static_cast<int>(row), 0, map.height - 1) *
                                            map.width +
                                        std::clamp(static_cast<int>(column), 0, map.width - 1))];
  }
  double total = 0.0;
  std::vector<double> weight(perPixel.size());
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * map.width + x);
      // A pixel's weight: luminance x sin(theta) at its row's centre (the solid angle it covers).
      weight[i] = luminance(glm::dvec3(map.radiance[i])) * std::sin((y + 0.5) * kPi / map.height);
      total += weight[i];
    }
  // The standard error of a share is under 0.0012.
  for (std::size_t i = 0; i < perPixel.size(); ++i)
    EXPECT_NEAR(perPixel[i] / static_cast<double>(kDraws), weight[i] / total, 0.005)
        << "pixel " << i;
  EXPECT_EQ(perPixel[3], 0);
  EXPECT_LT(disagreements, kDraws / 200);  // 0.5%
}

}  // namespace
}  // namespace lightbake::test

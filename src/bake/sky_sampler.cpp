#include "bake/sky_sampler.h"

#include <algorithm>
#include <cmath>

#include "core/math.h"

namespace lightbake {

namespace {

// A floor on a row's or pixel's step in its cumulative distribution, which a draw divides by: a
// step of zero (a black row or pixel, drawn only by rounding) then gives a finite quotient that
// the clamp brings into [0, 1], not a NaN.
constexpr double kMinimumCdfStep = 1e-300;

// The index i with cdf[i] <= u < cdf[i + 1], skipping empty entries.
int findInterval(const double* cdf, int count, double u) {
  const double* it = std::upper_bound(cdf, cdf + count + 1, u);
  return std::clamp(static_cast<int>(it - cdf) - 1, 0, count - 1);
}
}  // namespace

SkySampler::SkySampler(const EnvironmentMap& map) : width_(map.width), height_(map.height) {
  if (width_ <= 0 || height_ <= 0) return;
  const auto w = static_cast<std::size_t>(width_);
  rowCdf_.assign(static_cast<std::size_t>(height_) + 1, 0.0);
  columnCdf_.assign((w + 1) * static_cast<std::size_t>(height_), 0.0);
  pixelProbability_.assign(w * static_cast<std::size_t>(height_), 0.0f);
  std::vector<double> weight(pixelProbability_.size());
  for (int y = 0; y < height_; ++y) {
    const double sinTheta = std::sin((y + 0.5) * kPi / height_);
    double* cdf = &columnCdf_[static_cast<std::size_t>(y) * (w + 1)];
    for (int x = 0; x < width_; ++x) {
      const glm::vec3& l = map.radiance[static_cast<std::size_t>(y) * w + x];
      const double brightness = luminance(glm::dvec3(l));
      weight[static_cast<std::size_t>(y) * w + x] = brightness * sinTheta;
      cdf[x + 1] = cdf[x] + brightness * sinTheta;
    }
    rowCdf_[static_cast<std::size_t>(y) + 1] = rowCdf_[static_cast<std::size_t>(y)] + cdf[w];
    if (cdf[w] > 0)
      for (std::size_t x = 1; x <= w; ++x) cdf[x] /= cdf[w];
  }
  total_ = rowCdf_.back();
  if (total_ <= 0) return;
  for (double& c : rowCdf_) c /= total_;
  for (std::size_t i = 0; i < weight.size(); ++i)
    pixelProbability_[i] = static_cast<float>(weight[i] / total_);
}

glm::vec3 SkySampler::sample(float u1, float u2, float& pdf) const {
  const int y = findInterval(rowCdf_.data(), height_, u1);
  const double rowLow = rowCdf_[static_cast<std::size_t>(y)];
  const double rowHigh = rowCdf_[static_cast<std::size_t>(y) + 1];
  const double* cdf = &columnCdf_[static_cast<std::size_t>(y) * (width_ + 1)];
  const int x = findInterval(cdf, width_, u2);
  // Uniform within the pixel, reusing what is left of each uniform.
  const double fy =
      std::clamp((u1 - rowLow) / std::max(rowHigh - rowLow, kMinimumCdfStep), 0.0, 1.0);
  const double fx =
      std::clamp((u2 - cdf[x]) / std::max(cdf[x + 1] - cdf[x], kMinimumCdfStep), 0.0, 1.0);
  const double u = (x + fx) / width_, v = (y + fy) / height_;
  const double phi = (u - 0.5) * 2.0 * kPi, theta = v * kPi;
  const double sinTheta = std::sin(theta);
  const glm::vec3 direction(static_cast<float>(sinTheta * std::sin(phi)),
                            static_cast<float>(std::cos(theta)),
                            static_cast<float>(-sinTheta * std::cos(phi)));
  pdf = sinTheta > 0
            ? static_cast<float>(pixelProbability_[static_cast<std::size_t>(y) * width_ + x] *
                                 width_ * height_ / (2.0 * kPi * kPi * sinTheta))
            : 0.0f;
  return direction;
}

float SkySampler::pdf(const glm::vec3& d) const {
  if (empty()) return 0.0f;
  const double u = 0.5 + std::atan2(d.x, -d.z) / (2.0 * kPi);
  const double theta = std::acos(std::clamp(static_cast<double>(d.y), -1.0, 1.0));
  const int x = std::clamp(static_cast<int>(u * width_), 0, width_ - 1);
  const int y = std::clamp(static_cast<int>(theta / kPi * height_), 0, height_ - 1);
  const double sinTheta = std::sin(theta);
  if (sinTheta <= 0) return 0.0f;
  return static_cast<float>(pixelProbability_[static_cast<std::size_t>(y) * width_ + x] * width_ *
                            height_ / (2.0 * kPi * kPi * sinTheta));
}

}  // namespace lightbake

// Importance sampling of an equirectangular sky: directions drawn in proportion to the sky's
// radiance, so a small bright sun converges as fast as a dim overcast.
#pragma once

#include <cstdint>
#include <vector>

#include <lightbake/scene.h>

namespace lightbake {

// Directions drawn by the sky's pixels, row then column, each by inverting a cumulative
// distribution (Pharr, Jakob, Humphreys, "Physically Based Rendering", 3rd ed., 13.6.7,
// "Piecewise-Constant 2D Distributions"); uniform within the pixel.
class SkySampler {
 public:
  // Pixels weighted by luminance x sin(theta), the solid angle a row of the image covers.
  explicit SkySampler(const EnvironmentMap& map);

  bool empty() const { return total_ <= 0.0; }
  // A direction drawn with density pdf(direction) per steradian, from two uniforms in [0,1).
  glm::vec3 sample(float u1, float u2, float& pdf) const;
  // Density per steradian of drawing `direction` (unit).
  float pdf(const glm::vec3& direction) const;

 private:
  int width_ = 0, height_ = 0;
  std::vector<double> rowCdf_;     // height_ + 1 entries, 0 .. 1
  std::vector<double> columnCdf_;  // per row, width_ + 1 entries, 0 .. 1
  std::vector<float> pixelProbability_;
  double total_ = 0.0;
};

}  // namespace lightbake

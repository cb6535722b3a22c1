// Constants and small functions that every stage uses: pi, angles, luminance.
#pragma once

#include <cmath>

#include <glm/glm.hpp>

namespace lightbake {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kInvPi = 1.0 / kPi;
constexpr float kPiF = static_cast<float>(kPi);
constexpr float kTwoPiF = static_cast<float>(kTwoPi);
constexpr float kInvPiF = static_cast<float>(kInvPi);
constexpr float kHalfPiF = static_cast<float>(kPi / 2.0);

// Degrees to radians as (degrees x pi) / 180, in the precision of the argument.
constexpr double radiansFromDegrees(double degrees) {
  return degrees * kPi / 180.0;
}
constexpr float radiansFromDegrees(float degrees) {
  return degrees * kPiF / 180.0f;
}

// Rec. 709 / sRGB luminance of linear RGB (the weights of ITU-R BT.709's Y).
constexpr double kLuminanceR = 0.2126, kLuminanceG = 0.7152, kLuminanceB = 0.0722;
inline float luminance(const glm::vec3& c) {
  return static_cast<float>(kLuminanceR) * c.r + static_cast<float>(kLuminanceG) * c.g +
         static_cast<float>(kLuminanceB) * c.b;
}
inline double luminance(const glm::dvec3& c) {
  return kLuminanceR * c.r + kLuminanceG * c.g + kLuminanceB * c.b;
}

// `value` (positive) rounded down to three significant digits, so that a density a message
// names is the one that was tried.
inline double roundDown3(double value) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(value)) - 2);
  return std::floor(value / magnitude) * magnitude;
}

}  // namespace lightbake

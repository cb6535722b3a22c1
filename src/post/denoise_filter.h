// The settings of the indirect-light denoiser (denoise.cpp), for tests and benchmarks that want
// other values than cleanLightmaps uses.
#pragma once

#include <vector>

#include "post_internal.h"

namespace lightbake::post {

// An edge-avoiding a-trous filter (5 x 5 B3-spline taps, spread 1, 2, 4, ... texels apart in
// successive iterations) over each chart's texels, in the manner of SVGF (Schied et al. 2017)
// with the variance estimated in space instead of time.
struct DenoiseSettings {
  // Iterations of the 5 x 5 kernel; the last one reaches 2 * (2^iterations - 1) texels away.
  int iterations = 4;
  // Luminance edge-stopping: two texels stop mixing when their indirect luminance differs by
  // several times the local noise (standard deviation) still left.
  float luminanceSigma = 4.0f;
  // Texels whose shading normals meet at a cosine below this never mix (a crease), above it
  // they mix in proportion to cosine^normalPower.
  float creaseCosine = 0.9f;
  float normalPower = 32.0f;
  // A texel whose point lies off the other's tangent plane by planeSigma texel sizes (times the
  // tap spacing) counts only exp(-1/2).
  float planeSigma = 1.0f;
  // Each kernel fits a plane to its taps instead of averaging them: no bias where the taps lie
  // on one side of a slope (chart borders, creases, edges found by luminance).
  bool linearFit = true;
  // Added to the taps' covariance (in taps^2; the full kernel's is 1 per axis) before the slope
  // is solved for: larger values trust noisy slopes less and lean towards the mean.
  float slopeRidge = 0.1f;
  // What the filter took from each texel (raw - filtered) goes back, spread over the texels of
  // its surface within this many texels (0: not at all): keeps each region's mean.
  int residualRadius = 8;
};

// denoiseIndirect with chosen settings.
void denoiseIndirect(std::vector<PageView>& pages, const Atlas& atlas,
                     const DenoiseSettings& settings);

}  // namespace lightbake::post

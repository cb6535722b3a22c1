// Comparing two images, as `lightbake compare` does: a render against a reference
// (renderReference), or any two renders of one view. Image A is the one under test, B the
// reference: errors are relative to B.
//
// The measures, over the counted pixels (those the mask allows, with finite values in both), on
// linear RGB, Y being Rec. 709 luminance:
// - relativeRmse: sqrt(sum (a - b)^2 / sum b^2), sums over pixels and the three channels: the
//   RMS error over the RMS of B (a normalized RMSE; 0.1 for A = 1.1 B).
// - pixelRelativeRmse: sqrt(mean ((Ya - Yb) / max(Yb, eps))^2), each pixel's relative error in
//   luminance, eps = 1% of B's mean luminance so that black pixels of B do not divide by zero
//   (0.1 for A = 1.1 B too; larger than relativeRmse where the error sits in dark pixels).
// - meanRatio: mean Ya / mean Yb (1.1 for A = 1.1 B): the bias of the exposure as a whole.
// - psnr: 10 log10(peak^2 / MSE) dB, MSE over pixels and channels, peak the largest channel
//   value of B (infinite when A = B).
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace lightbake {

// An image as compare reads it.
struct ComparedImage {
  std::string path;  // for messages
  int width = 0, height = 0;
  int channels = 0;            // in the file: 1 (grey) to 4 (RGBA); alpha is not compared
  std::vector<glm::vec3> rgb;  // linear, per pixel, rows top to bottom; grey as r = g = b
};

// Reads an OpenEXR (.exr, as it is), Radiance (.hdr, as it is) or 8-bit image (PNG, JPEG, TGA,
// BMP: code values / 255, sRGB-decoded to linear). Throws Error naming the file when it is
// missing or cannot be decoded.
ComparedImage readComparedImage(const std::filesystem::path& path);

struct CompareOptions {
  // Pixels count where the mask's luminance is at least 0.5 (white counts, black does not); it
  // must be the images' size. Null: every pixel counts.
  const ComparedImage* mask = nullptr;
  // The heat map's colour scale: relative error (Ya - Yb) / max(Yb, eps) from -heatRange (blue)
  // through 0 (black) to +heatRange (red, then yellow), clamped beyond.
  float heatRange = 0.2f;
};

struct CompareResult {
  std::size_t pixels = 0;     // in each image
  std::size_t counted = 0;    // those the measures are over
  std::size_t masked = 0;     // left out by the mask
  std::size_t nonFinite = 0;  // left out for a NaN or infinite value in A or B
  double relativeRmse = 0.0, pixelRelativeRmse = 0.0, meanRatio = 1.0;
  double psnr = std::numeric_limits<double>::infinity();
  double rmse = 0.0;                // sqrt(MSE), over pixels and channels
  double meanA = 0.0, meanB = 0.0;  // mean luminance
  double peak = 0.0;                // of B, for PSNR
  double epsilon = 0.0;             // pixelRelativeRmse's floor on Yb
};

// Throws Error naming both files when the images differ in size or channel count (and the mask's
// file when it differs in size from them), and when no pixel is left to count.
CompareResult compareImages(const ComparedImage& a, const ComparedImage& b,
                            const CompareOptions& options = {});

// The per-pixel relative error in luminance as an RGB PNG (CompareOptions::heatRange's colours),
// pixels left out dark grey, with a colour bar from -heatRange to +heatRange along the bottom
// (a strip of max(8, height / 16) rows below the image).
std::vector<std::uint8_t> encodeHeatMapPng(const ComparedImage& a, const ComparedImage& b,
                                           const CompareOptions& options = {});

// The result as one JSON object (PSNR null when infinite), with the two files' names.
std::string compareJson(const CompareResult& result, const ComparedImage& a,
                        const ComparedImage& b);

}  // namespace lightbake

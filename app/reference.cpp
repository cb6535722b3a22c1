#include "reference.h"

#include <cstdio>
#include <iostream>

#include <fmt/format.h>

#include "cli_util.h"
#include "exit_codes.h"

namespace lightbake::cli {

void addReferenceOptions(CLI::App* cmd, ReferenceArgs& a) {
  CLI::Option* reference = cmd->add_flag(
      "--reference", a.enabled,
      "path-trace the lit view instead of reading the light map: the ground truth it "
      "approximates, from the same camera, lights, emission and sky (see `lightbake compare`)");
  cmd->add_option("--samples", a.options.samples,
                  "--reference: paths per pixel, rounded up to a multiple of --supersample "
                  "squared")
      ->check(wholeNumber(1, 1 << 20))
      ->capture_default_str()
      ->needs(reference);
  cmd->add_flag("--jitter", a.options.jitter,
                "--reference: jitter the paths over each sample's square (anti-aliased edges) "
                "instead of tracing them through render()'s sample points")
      ->needs(reference);
  cmd->add_option("--bounces", a.options.lighting.bounces,
                  "--reference: indirect bounces after direct light at most, as bake's "
                  "--bounces; default: until Russian roulette ends the path, as the bake's")
      ->check(wholeNumber(0))
      ->needs(reference);
  cmd->add_option("--sky", a.sky,
                  "--reference: the sky the bake had: constant radiance L or R G B, or an "
                  "equirectangular image (.hdr)")
      ->expected(1, 3)
      ->check(checkSkyValue)
      ->needs(reference);
  cmd->add_option("--light-radius", a.options.lighting.lightRadiusOverride,
                  "--reference: as bake's --light-radius")
      ->check(finiteNumber(Bound::NonNegative))
      ->needs(reference);
  cmd->add_option("--sun-angle", a.options.lighting.sunAngleOverrideDegrees,
                  "--reference: as bake's --sun-angle")
      ->check(finiteNumber(Bound::NonNegative, 90))
      ->needs(reference);
  cmd->add_option("--seed", a.options.lighting.seed, "--reference: random seed")
      ->capture_default_str()
      ->needs(reference);
}

RenderResult renderReferenceImage(const Scene& scene, const RenderArgs& a) {
  if (a.reference.sky.size() == 2)
    throw OptionsError("BakeOptions::skyRadiance", "--sky takes one value (grey) or three (R G B)");
  ReferenceOptions options = a.reference.options;
  EnvironmentMap skyMap;
  setSky(a.reference.sky, options.lighting, skyMap);
  const int samples = referenceSamplesPerPixel(a.render, options);
  const std::string bounces = options.lighting.bounces == kUnboundedBounces
                                  ? fmt::format(
                                        "bounces until Russian roulette ends the path "
                                        "(at most {})",
                                        kBounceCap)
                                  : fmt::format("{} bounces", options.lighting.bounces);
  std::fprintf(stderr, "reference: path tracing %d paths per pixel, %s%s\n", samples,
               bounces.c_str(),
               samples != options.samples ? fmt::format(" (--samples {} rounded up to a multiple "
                                                        "of --supersample squared)",
                                                        options.samples)
                                                .c_str()
                                          : "");
  return renderReference(scene, a.render, options);
}

CLI::App* addCompare(CLI::App& app, CompareArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Measure image A against reference B: relative RMSE, mean ratio, PSNR, and a heat map");
  cmd->add_option("A", a.a, "image under test (.exr, .hdr, .png)")->required();
  cmd->add_option("B", a.b, "reference image, the same size and channel count")->required();
  cmd->add_option("--mask", a.mask, "image the same size: only its white pixels count");
  cmd->add_option("-o,--heat-map", a.heatMap,
                  "write a .png of each pixel's relative error in luminance (blue: A darker, "
                  "red to yellow: A brighter), a colour bar from -range to +range below it");
  cmd->add_option("--heat-range", a.options.heatRange,
                  "relative error at the ends of the heat map's colour scale")
      ->check(finiteNumber(Bound::Positive))
      ->capture_default_str();
  cmd->add_flag("--json", a.json, "print JSON instead of text");
  return cmd;
}

int runCompare(const CompareArgs& a) {
  if (!a.heatMap.empty()) {
    if (lowerExtension(a.heatMap) != ".png")
      throw OptionsError("CompareOptions::heatMap", "the heat map (-o) must end in .png");
    installInterruptHandlers();
    checkFolderWritable(std::filesystem::path(a.heatMap).parent_path().empty()
                            ? std::filesystem::path(".")
                            : std::filesystem::path(a.heatMap).parent_path());
  }
  const ComparedImage imageA = readComparedImage(a.a), imageB = readComparedImage(a.b);
  ComparedImage mask;
  CompareOptions options = a.options;
  if (!a.mask.empty()) {
    mask = readComparedImage(a.mask);
    options.mask = &mask;
  }
  const CompareResult r = compareImages(imageA, imageB, options);
  if (a.json) {
    std::cout << compareJson(r, imageA, imageB);
  } else {
    std::printf("%s vs %s: %zu of %zu pixels counted (%zu masked, %zu not finite)\n",
                imageA.path.c_str(), imageB.path.c_str(), r.counted, r.pixels, r.masked,
                r.nonFinite);
    std::printf("relative RMSE        %.4f  (sqrt(sum (A-B)^2 / sum B^2), RGB)\n", r.relativeRmse);
    std::printf("per-pixel rel. RMSE  %.4f  (sqrt(mean ((Ya-Yb) / max(Yb, %.3g))^2), luminance)\n",
                r.pixelRelativeRmse, r.epsilon);
    std::printf("mean ratio           %.4f  (mean Ya / mean Yb = %.6g / %.6g)\n", r.meanRatio,
                r.meanA, r.meanB);
    if (std::isfinite(r.psnr))
      std::printf("PSNR                 %.2f dB  (peak %.6g, the largest value of B)\n", r.psnr,
                  r.peak);
    else
      std::printf("PSNR                 inf  (the images are equal)\n");
  }
  if (!a.heatMap.empty()) {
    writeFileAtomic(a.heatMap, encodeHeatMapPng(imageA, imageB, options));
    std::fprintf(stderr, "wrote %s (relative error from -%g to +%g)\n", a.heatMap.c_str(),
                 options.heatRange, options.heatRange);
  }
  return kSuccess;
}

}  // namespace lightbake::cli
